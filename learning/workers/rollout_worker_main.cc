#include <iostream>

#include "learning/workers/commands.h"

int main(int argc, char** argv) { return evb::workers::RunRolloutWorker(argc, argv, std::cout, std::cerr); }
