#include <iostream>

#include "tools/commands.h"

int main(int argc, char** argv) { return evb::tools::RunRewardScore(argc, argv, std::cout, std::cerr); }
