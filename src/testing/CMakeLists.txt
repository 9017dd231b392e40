# Test-only helpers (not part of the installed libraries).
chorus_add_library(testing SOURCES data.cpp DEPS GTest::gtest)
target_compile_definitions(chorus_testing PRIVATE CHORUS_DATA_DIR="${CHORUS_DATA_DIR}"
                                                  CHORUS_BIN_DIR="${PROJECT_BINARY_DIR}/bin")
