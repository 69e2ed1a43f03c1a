"""Hand-computed cases for every AFVNN layer and AVCDM stage on tiny inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference.as_written import (
    cartridges,
    correlation,
    direction_potentials,
    excitatory_flow,
    luminance,
    neighbour_mean,
    photoreceptors,
)

from afvnn_cli.avcdm.alarm import SpikeWindow, collision_alarm, direction_indicator
from afvnn_cli.avcdm.direction import block_sums
from afvnn_cli.avcdm.spiking import (
    AdaptiveThreshold,
    history_weights,
    relative_change,
    spikes,
    threshold,
)
from afvnn_cli.core.lamina import CartridgeChange
from afvnn_cli.core.lobula import lobula_input
from afvnn_cli.core.medulla import medulla_output
from afvnn_cli.core.shunting import shunting_step

UNIFORM = np.full((3, 3), 1 / 9)


def test_retina_is_mean_of_this_and_last_frame_on_unit_scale():
    a = np.array([[0, 255]], dtype=np.uint8)
    b = np.array([[255, 51]], dtype=np.uint8)
    p = photoreceptors(luminance(b, "unit"), luminance(a, "unit"))
    np.testing.assert_allclose(p, [[0.5, 0.6]])
    assert luminance(b, "8bit")[0, 1] == 51.0


def test_cartridges_take_valid_3x3_means_inside_each_8x8_block():
    p = np.arange(32 * 32, dtype=np.float64).reshape(32, 32)
    X = cartridges(p, UNIFORM)
    assert X.shape == (24, 24)
    # cartridge (6i+k, 6j+l) sums rows 8i+k..8i+k+2, cols 8j+l..8j+l+2
    for i, j, k, l in [(0, 0, 0, 0), (1, 2, 5, 3), (3, 3, 5, 5), (2, 0, 1, 4)]:
        r, c = 8 * i + k, 8 * j + l
        assert X[6 * i + k, 6 * j + l] == pytest.approx(p[r:r + 3, c:c + 3].mean())
    # the 3x3 mean of a linear ramp is its centre value
    assert X[0, 0] == p[1, 1]


@pytest.mark.parametrize("w", [UNIFORM, np.outer([1.0, 2.0, -1.0], [0.5, 0.0, 3.0]),
                               np.arange(9.0).reshape(3, 3) ** 2],
                         ids=["box", "rank-1 asymmetric", "general"])
@pytest.mark.parametrize("scale", ["unit", "8bit"])
def test_cartridge_change_equals_eq1_then_eq2_then_the_difference(w, scale):
    # E = X(t) - X(t-1) straight from the frames (linearity) against Eq. (1), (2) in turn;
    # the rank-1 kernels take the separable filter, so an orientation slip shows here
    rng = np.random.default_rng(4)
    frames = [rng.integers(0, 256, (2, 32, 40), dtype=np.uint8) for _ in range(5)]
    change = CartridgeChange((2, 32, 40), w, 1 / 255 if scale == "unit" else 1.0)
    out = np.empty((2, 24, 30))
    L = [luminance(f, scale) for f in frames]
    X_prev = cartridges(L[0], w)
    for t, f in enumerate(frames):
        X = cartridges(photoreceptors(L[t], L[max(t - 1, 0)]), w)
        np.testing.assert_allclose(change(f, out), X - X_prev, rtol=0, atol=1e-12 * np.abs(X).max())
        X_prev = X


def test_cartridges_weights_are_not_flipped():
    p = np.zeros((8, 8))
    p[0, 0] = 1.0
    w = np.zeros((3, 3))
    w[0, 0] = 2.0  # weight on the (u=0, v=0) photoreceptor of each window
    assert cartridges(p, w)[0, 0] == 2.0
    assert cartridges(p, w)[1, 1] == 0.0


def test_neighbour_mean_border_rules():
    E = np.arange(9, dtype=np.float64).reshape(3, 3)
    # the centre has all 8 neighbours: (36 - 4) / 8
    for border in ("replicate", "zero", "mean-existing"):
        assert neighbour_mean(E, border)[1, 1] == pytest.approx(4.0)
    # corner (0, 0): neighbours 1, 3, 4 exist
    assert neighbour_mean(E, "zero")[0, 0] == pytest.approx(8 / 8)
    assert neighbour_mean(E, "mean-existing")[0, 0] == pytest.approx(8 / 3)
    # replicate pads with 0,0,0,0,1,3 outside: 1+3+4 + 0+0+0+1+3 = 12
    assert neighbour_mean(E, "replicate")[0, 0] == pytest.approx(12 / 8)


def test_excitatory_flow_subtracts_the_delayed_neighbour_mean():
    E = np.zeros((3, 3))
    E[1, 1] = 1.0
    E_prev = np.ones((3, 3)) * 0.8
    np.testing.assert_allclose(excitatory_flow(E, E_prev, "replicate"), E - 0.8)


def test_shunting_exact_step_hand_values():
    # dx/dt = -(A+|u|) x + B u from x = 0: x = B u / (A+|u|) * (1 - e^{-(A+|u|) dt})
    x = shunting_step(np.array([0.0]), np.array([1.0]), 5.0, 10.0, 1.0, "bounded")
    assert x[0] == pytest.approx(10 / 6 * (1 - math.exp(-6)))
    x = shunting_step(np.array([1.0]), np.array([-1.0]), 5.0, 10.0, 0.5, "bounded")
    inf = -10 / 6
    assert x[0] == pytest.approx(inf + (1 - inf) * math.exp(-3))
    # literal form with u = -A: rate 0, x grows linearly by B u dt
    x = shunting_step(np.array([0.0]), np.array([-5.0]), 5.0, 10.0, 0.1, "literal")
    assert x[0] == pytest.approx(-5.0)


def test_shunting_stays_bounded_for_any_input():
    rng = np.random.default_rng(0)
    u = rng.normal(0, 1e4, 1000)
    for form in ("bounded", "literal"):
        x = np.zeros(1000)
        for _ in range(5):
            x = shunting_step(x, u, 2.0, 2.0, 1.0, form)
            assert np.all(np.isfinite(x)) and np.all(np.abs(x) <= 2.0)
    x = shunting_step(np.zeros(1000), u, 2.0, 2.0, 1.0, "bounded")
    assert np.all(np.abs(x) < 2.0)


def test_correlation_equals_the_eight_term_sum():
    rng = np.random.default_rng(1)
    x, xp = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
    m = correlation(x, xp, 1)
    assert m.shape == (2, 2)
    for p in range(2):
        for q in range(2):
            c, cp = x[3 * p + 1, 3 * q + 1], xp[3 * p + 1, 3 * q + 1]
            terms = [c * xp[3 * p + u, 3 * q + v] - x[3 * p + u, 3 * q + v] * cp
                     for u in range(3) for v in range(3) if (u, v) != (1, 1)]
            assert m[p, q] == pytest.approx(sum(terms))
    np.testing.assert_allclose(correlation(x, xp, -1), -m)


def test_medulla_sigmoid_is_zero_at_rest():
    assert medulla_output(np.array([0.0]), "exp(-m)")[0] == 0.0
    assert medulla_output(np.array([1.0]), "exp(1-m)")[0] == pytest.approx(0.0)
    expected = 1 / (1 + math.exp(-2)) - 0.5
    assert medulla_output(np.array([2.0]), "exp(-m)")[0] == pytest.approx(expected)
    assert np.all(np.isfinite(medulla_output(np.array([-1e6, 1e6]), "exp(-m)")))


@pytest.mark.parametrize(("sigmoid", "shift"), [("exp(-m)", 0.0), ("exp(1-m)", 1.0)])
def test_medulla_output_is_eq6_logistic_over_its_whole_range(sigmoid, shift):
    # computed as tanh((m - shift) / 2) / 2: the same function as Eq. (6)'s logistic
    m = np.linspace(-40.0, 40.0, 801)
    logistic = 1.0 / (1.0 + np.exp(-(m - shift))) - 0.5
    np.testing.assert_allclose(medulla_output(m, sigmoid), logistic, rtol=0, atol=1e-15)
    assert np.all(np.abs(medulla_output(m, sigmoid)) <= 0.5)


def test_direction_points_the_way_activity_moved():
    # activity at the left neighbour at t-1 and at the centre at t: motion to the right
    xp, x = np.zeros((3, 3)), np.zeros((3, 3))
    xp[1, 0], x[1, 1] = 1.0, 1.0
    h, v = direction_potentials(x, xp, -1)
    assert h[0, 0] == pytest.approx(1.0) and v[0, 0] == pytest.approx(0.0)
    # from the up-right neighbour to the centre: down-left, both components cos(pi/4)
    xp, x = np.zeros((3, 3)), np.zeros((3, 3))
    xp[0, 2], x[1, 1] = 1.0, 1.0
    h, v = direction_potentials(x, xp, -1)
    assert h[0, 0] == pytest.approx(-math.sqrt(0.5)) and v[0, 0] == pytest.approx(-math.sqrt(0.5))
    # the printed sign (+1) points the other way
    h1, v1 = direction_potentials(x, xp, 1)
    assert (h1[0, 0], v1[0, 0]) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))


def test_lobula_input_is_the_change_of_the_summed_medulla():
    drive, total = lobula_input(np.full((1, 2, 2), 0.25), np.array([0.4]))
    assert total[0] == pytest.approx(1.0) and drive[0] == pytest.approx(0.6)


def test_history_weights_decay_linearly_and_sum_to_one():
    np.testing.assert_allclose(history_weights(5, 0.1), np.array([0.9, 0.8, 0.7, 0.6, 0.5]) / 3.5)
    np.testing.assert_allclose(history_weights(3, 0.0), [1 / 3] * 3)


def test_threshold_four_cases_of_eq_9():
    tau = 0.25
    y = np.array([-0.1, 0.5, 0.5, 0.5])
    y_hat = np.array([0.7, -0.2, 0.6, 0.1])
    np.testing.assert_allclose(threshold(y, y_hat, tau), [0.0, 0.75, 0.85, 0.25])
    assert relative_change(np.array([0.6]), np.array([0.2]), 1e-6)[0] == pytest.approx(0.5)
    # the guard keeps the denominator away from zero
    assert np.isfinite(relative_change(np.array([1e-9]), np.array([-1e-9]), 1e-6)[0])


def test_spike_at_zero_reading():
    y, sigma = np.array([0.0, 0.3, 0.2]), np.array([0.0, 0.25, 0.25])
    assert spikes(y, sigma, False).tolist() == [False, True, False]
    assert spikes(y, sigma, True).tolist() == [True, True, False]


def test_adaptive_threshold_over_a_rising_then_steady_potential():
    at = AdaptiveThreshold(l=5, lam=0.1, tau=0.25, eps=1e-6, spike_at_zero=False)
    out = [at.step(np.array([y])) for y in (0.0, 0.2, 0.6, 0.9, 0.9, 0.9)]
    s = [bool(o[1][0]) for o in out]
    # 0.6 after 0.2: Ybar = 0.2*0.9/3.5, Yhat = (0.6-Ybar)/(0.6+Ybar) > tau -> sigma = Yhat + tau
    y_bar = 0.2 * 0.9 / 3.5
    y_hat = (0.6 - y_bar) / (0.6 + y_bar)
    assert out[2][0][0] == pytest.approx(y_hat + 0.25)
    assert s[2] == (y_hat + 0.25 <= 0.6)
    assert s[0] is False and s[1] is False
    # a steady potential stops spiking once its history catches up (Yhat <= 0 -> Y + tau)
    at2 = AdaptiveThreshold(l=2, lam=0.1, tau=0.25, eps=1e-6, spike_at_zero=False)
    last = [at2.step(np.array([0.9])) for _ in range(4)][-1]
    assert last[0][0] == pytest.approx(0.9 + 0.25) and not last[1][0]


def test_spike_window_counts_s_p_plus_one_frames():
    w = SpikeWindow(S_p=3, N_p=2)
    got = [bool(w.step(np.array([s]))[0]) for s in (1, 0, 0, 1, 0, 0, 0, 1)]
    # frames k-3..k: spikes at 0 and 3 share a window only at k = 3; 3 and 7 never do
    assert got == [False, False, False, True, False, False, False, False]


def test_direction_indicator_and_alarm():
    h = np.array([0.0, 1.0, 1.0, -2.0, 0.0])
    v = np.array([-1.0, -1.0, -0.5, -3.0, 0.0])
    i_d = direction_indicator(h, v)
    assert i_d.tolist() == [True, True, False, True, False]
    i_p = np.array([True, False, True, True, True])
    assert collision_alarm(i_d, i_p).tolist() == [True, False, False, True, False]
    assert collision_alarm(i_d, i_p, "spikes").tolist() == i_p.tolist()


def test_block_sums_two_tilings_give_16_plus_9_blocks():
    s = block_sums(np.ones((2, 32, 32)))
    assert s.shape == (2, 25)
    assert np.all(s == 64.0)
    g = np.zeros((32, 32))
    g[4, 4] = 1.0  # in plain block 0 and in offset block 0
    s = block_sums(g)
    assert s[0] == 1.0 and s[16] == 1.0 and s.sum() == 2.0


def test_expansion_index_outward_inward_and_translation():
    from afvnn_cli.avcdm.direction import block_centres, expansion_index

    centres = block_centres(32, 32)
    assert centres.shape == (25, 2)
    assert tuple(centres[0]) == (4.0, 4.0) and tuple(centres[16]) == (8.0, 8.0)
    # vectors pointing away from the grid's centre (16, 16), v upward
    dx = centres[:, 1] - 16.0
    dy = 16.0 - centres[:, 0]
    norm = np.hypot(dx, dy)
    norm[norm == 0] = 1.0
    out = np.stack([dx / norm, dy / norm])[None]  # (1, 2, 25)
    # the centre block (offset tiling, index 20) has no direction: weight 0
    assert expansion_index(out, centres)[0] == pytest.approx(1.0)
    assert expansion_index(-out, centres)[0] == pytest.approx(-1.0)
    # every block moving right: the radial components cancel around the centroid
    right = np.zeros((1, 2, 25))
    right[0, 0] = 1.0
    assert abs(expansion_index(right, centres)[0]) < 1e-12
    assert expansion_index(np.zeros((1, 2, 25)), centres)[0] == 0.0


def test_one_direction_block_has_no_expansion_index():
    """A 32 x 32 retina's 8 x 8 medulla cells make one block; two blocks read an axis."""
    from afvnn_cli.avcdm.direction import block_centres, expansion_index

    one = block_centres(8, 8)
    assert one.tolist() == [[4.0, 4.0]]
    rng = np.random.default_rng(3)
    # The centre of activity of one block is that block's centre: no block lies outward.
    assert not expansion_index(rng.normal(size=(6, 2, 1)), one).any()
    two = block_centres(8, 16)  # a 64 x 32 retina: blocks left and right, none offset
    assert two.tolist() == [[4.0, 4.0], [4.0, 12.0]]
    apart = np.array([[[-1.0, 1.0], [0.0, 0.0]]])  # the left block left, the right right
    assert expansion_index(apart, two)[0] == pytest.approx(1.0)
    assert expansion_index(-apart, two)[0] == pytest.approx(-1.0)


def test_direction_or_expansion_alarm_rule():
    i_d = np.array([True, False, False, True])
    i_e = np.array([False, True, False, True])
    i_p = np.array([True, True, True, False])
    assert collision_alarm(i_d, i_p, "direction-or-expansion", i_e).tolist() == [
        True, True, False, False]
    with pytest.raises(ValueError):
        collision_alarm(i_d, i_p, "direction-or-expansion")
