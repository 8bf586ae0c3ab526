#include <iostream>

#include "learning/learner/commands.h"

int main(int argc, char** argv) { return evb::learner::RunTrainImitation(argc, argv, std::cout, std::cerr); }
