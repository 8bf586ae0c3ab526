#include <iostream>

#include "learning/sim/fidelity_tool.h"

int main(int argc, char** argv) { return evb::sim::RunSimFidelity(argc, argv, std::cout, std::cerr); }
