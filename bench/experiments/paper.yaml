# Back-end options of the paper-size experiments (bench/experiments/run passes this file as the
# base EXPERIMENT.yaml of every run): stage 1 by team alignment and restart rounds every 10 s,
# off by default (see distributed/options.h, FrameInitOptions::team). With them, paper-size Full
# runs end at the centralized solve's ATE (docs/benchmarks/experiments.md, stop 15).
backend:
  frame_init:
    team: true
  restart_period_s: 10
