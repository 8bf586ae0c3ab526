#include <iostream>

#include "tools/client_commands.h"

int main(int argc, char** argv) { return evb::tools::RunRewardShard(argc, argv, std::cout, std::cerr); }
