chorus_add_library(eval
  SOURCES team_trajectory.cpp association.cpp ate.cpp rpe.cpp loop_closures.cpp decisions.cpp
          report.cpp run_report.cpp run_report_format.cpp
  DEPS chorus::graph chorus::geometry chorus::common nlohmann_json::nlohmann_json)

chorus_add_test(test_eval
  SOURCES tests/ate_test.cpp tests/association_test.cpp tests/loop_closures_test.cpp
  DEPS chorus::eval)

chorus_add_test(test_eval_run_report SOURCES tests/run_report_test.cpp DEPS chorus::eval)
# End to end: `chorus run` with 3 robot processes (skips when bin/chorus is not built).
chorus_add_test(test_eval_run_e2e SOURCES tests/run_report_e2e_test.cpp DEPS chorus::eval
                LABELS robot TIMEOUT 240)
