# Benchmarks of the robot module: the store's append cost (bench/robot/run also runs robot
# processes through the chorus binary).
if(TARGET chorus_robot)
  chorus_add_bench(robot_store_bench SOURCES store_bench.cpp DEPS chorus::robot)
endif()
