# LGMD baseline (Yue & Rind 2006, IEEE TNN 17(3)), the system AVNS that Zhang, Yue & Zhang
# (2015) compare against in their Table 3. Use: afvnn detect VIDEO --model lgmd --lgmd-params
# lgmd (a shipped table's name, or a path to your own copy). These are the defaults of afvnn_cli/models/lgmd_params.py (LgmdParams);
# every key is optional. Readings and measurements: docs/lgmd.md.
#
# Scale: gray levels are used as 0-255 ("8bit"). T_de, T_FFI and delta_c are stated on that
# scale; on 0-1 ("unit") no G cell ever passes T_de = 15 and kappa stays at 0.5 (measured,
# docs/lgmd.md), so with "unit" divide T_de and T_FFI by 255.
luminance_scale: 8bit

# P layer: P_f = L_f - L_(f-1) + persistence * P_(f-1). Yue & Rind allow a decaying
# persistence of earlier P; public code uses the plain difference, so 0 (off).
persistence: 0.0

# I layer: 3x3 weights on the delayed P layer, centre 0, sides 1/4, corners 1/8
# (Yue & Rind 2006; MODEL-NOTES "LGMD baseline").
inhibition_kernel:
- [0.125, 0.25, 0.125]
- [0.25, 0.0, 0.25]
- [0.125, 0.25, 0.125]

# S layer: S = E - W_I * I. Public code uses 0.3-0.8 (MODEL-NOTES); 0.6 as in the public
# C# re-implementation github:Gary2017/LGMD Scripts/Yue2006.cs.
W_I: 0.6

# G layer: omega = delta_c + max|Ce| / C_w. C_w = 4 and delta_c = 0.01 as public code
# (MODEL-NOTES; the same in Gary2017/LGMD Yue2006.cs).
C_w: 4.0
delta_c: 0.01

# G layer: keep G where G * C_de >= T_de. C_de = 0.5, T_de = 15 on 0-255 (MODEL-NOTES,
# "as public implementations agree").
C_de: 0.5
T_de: 15.0

# Spike when kappa >= T_s. 0.88 is the value the AFVNN paper cites for AVNS ("initial spike
# threshold 0.88"); public code uses 0.78-0.86.
T_s: 0.88

# Collision when at least n_sp spikes fall in the last n_ts frames (MODEL-NOTES gives
# "e.g. 4 of 4, 3 of 5"); 4 of 4 = four successive spikes.
n_sp: 4
n_ts: 4

# FFI: spikes are suppressed while F = mean |P_(f-1)| >= T_FFI (0-255 scale). 10 as in
# github:Gary2017/LGMD Yue2006.cs; the paper gives no value.
T_FFI: 10.0

# Array precision of the P, I, S and G layers; K, kappa and FFI are summed in float64.
# float32 is ~1.5x faster and changed none of 29,040 decisions on 82 clips (58 synthetic,
# 24 real: python benchmarks/precision.py --model lgmd); float64 matches the former
# implementation to 1e-9 (docs/performance.md).
precision: float32

# Input size in pixels. 128 x 128 like AFVNN (the paper's retina), so that both models can
# share one decode (afvnn detect --model afvnn,lgmd).
width: 128
height: 128
# Before the resize, undo a shaking camera's shifts ('translation') or not ('none'); every
# model of a run must agree, since they share one decode.
gaze_stabilisation: none
black_bars: keep
