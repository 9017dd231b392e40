# Back-end options of the paper-size experiments (bench/experiments/run passes this file as the
# base EXPERIMENT.yaml of every run): stage 1 by team alignment and restart rounds every 10 s
# (the defaults since stop 16, written out so that the runs do not depend on them; see
# distributed/options.h, FrameInitOptions::team), and a longer peer timeout (below).
backend:
  frame_init:
    team: true
  restart_period_s: 10
  # 8 robot processes and a base station on 2 cores: a member's share of a whole-team round
  # can keep it silent for more than the default 5 s of wall time (tunnels Full: the final
  # restart round ended peer_lost after 5.0 s without an answer from robot 7).
  peer_timeout_s: 20
