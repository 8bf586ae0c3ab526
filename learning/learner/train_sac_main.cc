#include <iostream>

#include "learning/learner/train_sac_tool.h"

int main(int argc, char** argv) { return evb::learner::RunTrainSac(argc, argv, std::cout, std::cerr); }
