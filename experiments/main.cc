// hairlab: one executable, subcommands registered by experiments/cmd_*.cc.
#include "experiments/command.h"

int main(int argc, char** argv) { return hairlab::RunCommandLine(argc, argv); }
