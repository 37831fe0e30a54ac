# A coarse teleoperation command (keyboard or brain-machine interface, or the simulated user).
Header header
uint8 NONE=0
uint8 LEFT=1
uint8 RIGHT=2
uint8 command
