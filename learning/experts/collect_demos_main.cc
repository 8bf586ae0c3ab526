#include <iostream>

#include "learning/experts/commands.h"

int main(int argc, char** argv) { return evb::experts::RunCollectDemos(argc, argv, std::cout, std::cerr); }
