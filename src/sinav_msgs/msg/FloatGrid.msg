# A float32 grid, row-major (index = row * width + column), geometry given by the enclosing message.
float32[] data
