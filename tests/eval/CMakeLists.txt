# tests/eval: Table I metrics (unit) and the `armcap eval` command (system).
armcap_test(test_eval
  SOURCES test_eval.cpp
  LIBS algo_eval
  LABELS unit
)
armcap_test(test_eval_cli
  SOURCES test_eval_cli.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS system
)
add_dependencies(test_eval_cli armcap)  # runs the built binary
