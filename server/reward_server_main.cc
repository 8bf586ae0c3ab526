#include <iostream>

#include "server/server_app.h"

int main(int argc, char** argv) { return evb::server::RunRewardServer(argc, argv, std::cout, std::cerr); }
