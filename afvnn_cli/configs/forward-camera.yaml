# afvnn: forward-facing cameras (dash cams, drones, hand-held), where an approaching object
# expands in place instead of moving down the image. Load with --params; every key left out
# keeps the paper's value (table1), so the network itself is the paper's.
#
# The alarm is the time-to-contact cue (docs/model.md): the relative growth rate g of the
# summed medulla output gives a time to contact n / g; alarm while it is <= 0.8 s, the view
# expands and the sum is large enough, for 0.1 s in a row.
#
# Evidence (docs/evaluation.md, "Forward-camera configuration"): on the 24 shared real clips
# plus constant-speed approaches at 30/60 fps and the 11-clip suite,
#   training (values chosen on all clips):  real 10/12 collisions hit, 2/12 negatives alarmed
#   cross-validated, 3 folds by clip (Optuna TPE on the training folds, seed 1):
#                                           real  8/12 hit,             4/12 alarmed
#   paper default: 5/12 hit, 2/12 alarmed;  LGMD baseline: 9/12 hit, 7/12 alarmed.
# Expect the cross-validated figure on footage of your own, not the training one.
alarm_rule: time-to-contact
medulla_response: rectified   # |m|: edges of either sign of Eq. (5)'s sum; grows as TTC^-3.5 as steadily
network_rate: reference       # the network steps at reference_fps (30): 60 fps video reads as 30
repeat_threshold: 0.2         # a repeated frame (15 fps content in a 30 fps file) is skipped
ttc_threshold: 0.8        # s: alarm while the estimated time to contact is at most this
ttc_exponent: 3.5         # sum M ~ (time to contact)^-3.5 on constant-speed approaches
growth_window: 0.3        # s: span of the least-squares slope of ln(sum M + floor)
growth_floor: 0.05        # keeps a near-zero sum from reading as growth
ttc_min_level: 0.2        # sum M at least this: an object big enough to act on
ttc_expansion_gate: 0.0   # the block directions must point outward on balance
ttc_persist: 0.1          # s the cue must hold
