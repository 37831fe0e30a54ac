# Installed by catkin (catkin_python_setup); never run this file by hand.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["sinav_core"], package_dir={"": "src"}))
