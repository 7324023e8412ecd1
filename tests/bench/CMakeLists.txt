# tests/bench: see tests/CMakeLists.txt

# model: forward kinematics, Jacobians, inverse dynamics (ns per call)
armcap_bench(bench_model SOURCES model_bench.cpp LIBS algo_model benchmark::benchmark)
