# The centralized reference without the weighted chordal relaxation at each GNC step (and its
# final chordal restart): the GNC schedule the distributed back-end runs. The distributed
# back-end ignores both options.
gnc:
  chordal_each_step: false
  final_chordal_restart: false
