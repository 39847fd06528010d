// SPDX-License-Identifier: Apache-2.0
// lisn_bench: runs LISN-Bench — tasks × methods × scenarios × repeats — on the deterministic
// simulator and prints the paper's Table II (and Table III) for what it ran. docs/benchmark.md.
// The runner is the library's (lisn/sim/bench.hpp): a program that registers a method of its
// own calls the same benchMain.
#include <lisn/sim/bench.hpp>

int main(int argc, char** argv) { return lisn::sim::benchMain(argc, argv); }
