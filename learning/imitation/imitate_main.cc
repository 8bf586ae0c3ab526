#include <iostream>

#include "learning/imitation/commands.h"

int main(int argc, char** argv) { return evb::imitation::RunImitate(argc, argv, std::cout, std::cerr); }
