# CMake generated Testfile for 
# Source directory: /work/main
# Build directory: /work/main/build-ij
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
subdirs("io")
subdirs("nn")
subdirs("core")
subdirs("tools")
subdirs("tests")
