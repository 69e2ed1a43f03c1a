# AFVNN / AVCDM parameters: the paper's Table 1, then every value the paper leaves open.
# Zhang, Yue & Zhang, Neurocomputing 153 (2015) 221-234. Loaded with --params; any key left
# out keeps the value below. `afvnn params show` prints the table with bounds; docs/model.md
# gives the evidence behind each "ours" choice.

# --- Table 1 (paper) ---------------------------------------------------------------------
A_l: 5.0        # Eq. (4), (13), (14) decay coefficient
B_l: 10.0       # Eq. (4), (13), (14) maximal activity
A_P: 2.0        # Eq. (7) decay coefficient
B_P: 2.0        # Eq. (7) amplitude: |membrane potential| < B_P
l: 5            # Eq. (6') history span of the adaptive threshold, frames
tau: 0.25       # Eq. (9) threshold offset, 0 < tau <= 0.5
S_p: 8          # Eq. (16) spike window: the printed sum runs over frames k-S_p..k (S_p+1 frames)
N_p: 5          # Eq. (16) spikes needed in the window, N_p <= S_p

# --- open in the paper (ours) ----------------------------------------------------------
lambda: 0.1     # ours: Eq. (6') "a small coefficient"; 0.1 gives weights 0.9..0.5 over l=5 frames
w_uv:           # ours: Eq. (2) "a neighbouring filter used for noise reduction": a 3x3 mean
  - [0.1111111111111111, 0.1111111111111111, 0.1111111111111111]
  - [0.1111111111111111, 0.1111111111111111, 0.1111111111111111]
  - [0.1111111111111111, 0.1111111111111111, 0.1111111111111111]
dt: 1.0         # ours: one exact (exponential) ODE step per frame; Euler with dt=1, A_l=5 diverges
luminance_scale: unit      # ours: L = gray/255; on 0-255 sensor noise saturates the LMCs
border: replicate          # ours: Eq. (3) neighbours beyond the lamina edge repeat the edge
shunting: bounded          # ours: -(A+|u|)x + B u keeps |x| < B as the paper asserts; the
                           #   printed one-term form diverges for u < -A ('literal', clipped)
medulla_sigmoid: exp(-m)   # ours: Eq. (6) prints exp(1 - m); exp(-m) is 0 at rest, as "- 0.5" implies
medulla_response: signed   # paper: Eq. (5) as printed; 'rectified' uses |m| (our option)
correlator_sign: -1        # ours: Eq. (5) with the printed sign gives a negative sum for an
                           #   approaching object; -1 makes approach positive (docs/model.md)
lobula_input: level        # ours: Eq. (7) prints the change of sum M; the level gives the
                           #   sustained potential of the paper's Fig. 5-7 ('difference' = printed)
direction_sign: -1         # ours: Eq. (12) as printed points opposite to the motion
direction_input: level     # ours: Eq. (13), (14) on the change of the block sums give only a
                           #   transient that flips sign; the level tracks steady motion
alarm_rule: direction-and-spikes   # paper: Eq. (17) C = I_D and I_P; options: 'spikes' (I_P
                                   #   alone), 'direction-or-expansion' ((I_D or I_E) and I_P)
expansion_threshold: 0.5   # ours: I_E of the 'direction-or-expansion' option (docs/model.md)
spike_at_zero: false       # ours: Eq. (10) read literally spikes at Y_lob = 0 = threshold
precision: float32         # ours: retina-lamina-medulla arrays; float32 is ~1.3x faster than
                           #   float64 and changed no decision on 82 clips (docs/performance.md)
eps: 1.0e-06               # ours: Eq. (8) guard of the denominator Y_lob + Ybar
width: 128                 # paper: 128 x 128 retina (multiples of 32)
height: 128
gaze_stabilisation: none   # ours: frames as decoded (the paper's camera is still)
black_bars: keep           # ours: frames whole (the paper's camera had no bars)
