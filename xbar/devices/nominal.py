"""What a controller that knows only the card predicts of a cell (compiled, per cell).

A real programming controller knows the nominal card, the state it wrote, the pulses it
applied and the clock -- not a cell's hidden state or its own spread parameters.  These
per-cell functions are its model, on the *nominal* parameter record ``pn``
(:data:`xbar.devices.packed.PARAMS`):

* :func:`nominal_step` -- the expected change of one noiseless pulse;
* :func:`nominal_count` -- the pulses a change needs, the pulse response inverted over the
  whole train;
* :func:`nominal_train` -- the state after a train (the controller's belief after it);
* :func:`state_reading` -- a believed state moved to present a read conductance (a verify).

They call the per-cell physics of :mod:`xbar.devices.packed`, so the model and the cells follow
one physics, at different parameters.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices import packed as P
from xbar.devices import rram


@numba.njit(cache=True, inline="always")
def nominal_step(m, positions, pn, x0, x1, polarity, amplitude_V, q0, q1):
    """Expected conductance change of one noiseless pulse of a *nominal* cell (parameters
    ``pn``, factors ``q0, q1`` of :func:`pulse_factors` at ``pn``) in state ``(x0, x1)``:
    what a controller that knows only the card predicts, S; 0 at the bound."""
    if m == P.MODEL_SPIN:
        last = positions - 1.0
        if (polarity > 0 and x0 >= last) or (polarity < 0 and x0 <= 0.0):
            return 0.0
        dg = (pn.spin_g_p_S - pn.spin_g_ap_S) / last
        return q0 * dg if polarity > 0 else -q0 * dg
    if m == P.MODEL_SNO:
        _, _, t_f, t_s = P.sno_law(pn, polarity)
        dxf = (t_f - x0) * (1.0 - q0)
        dxs = (t_s - x1) * (1.0 - q1)
        return -pn.sno_g0_S * (pn.sno_amp_fast * dxf + pn.sno_amp_slow * dxs)
    g1 = rram.pulse_strength_cell(
        x0,
        polarity,
        amplitude_V,
        q0,
        1.0,
        pn.rram_g_min_S,
        pn.rram_g_max_S,
        pn.rram_dg_pot_S,
        pn.rram_dg_dep_S,
        pn.rram_nl_pot,
        pn.rram_nl_dep,
        pn.rram_v_set_V,
        False,
        0,
    )
    return g1 - x0


@numba.njit(cache=True, inline="always")
def nominal_count(m, positions, pn, x0, x1, polarity, amplitude_V, q0, q1, lq0, lq1, dg_S):
    """Pulses of one polarity a *nominal* cell in state ``(x0, x1)`` needs for the conductance
    change ``dg_S`` (same sign as ``polarity``): the nominal pulse response inverted over the
    whole train, as a real number (``inf`` beyond what the train can reach).  ``q0, q1`` are
    the nominal :func:`pulse_factors`, ``lq0, lq1`` their logarithms (SNO).

    SNO: ``n`` pulses give ``dG(n) = A_f (1 - q_f^n) + A_s (1 - q_s^n)`` exactly, solved for
    ``n`` by Newton's method from below.  RRAM: the step's state dependence integrated as a
    continuum, ``n = (e^{nl x1} - e^{nl x0}) / (nl c)``.  Spin: the expected step is
    constant, ``n = dG / (P dG_position)``.
    """
    if dg_S == 0.0:
        return 0.0
    if m == P.MODEL_SPIN:
        step = nominal_step(m, positions, pn, x0, x1, polarity, amplitude_V, q0, q1)
        return dg_S / step if step * polarity > 0.0 else np.inf
    if m == P.MODEL_SNO:
        _, _, t_f, t_s = P.sno_law(pn, polarity)
        a_f = -pn.sno_g0_S * pn.sno_amp_fast * (t_f - x0)
        a_s = -pn.sno_g0_S * pn.sno_amp_slow * (t_s - x1)
        reach = a_f + a_s
        if reach * polarity <= 0.0 or abs(dg_S) >= abs(reach) * (1.0 - 1e-12):
            return np.inf
        lf = lq0
        ls = lq1
        step1 = a_f * (1.0 - q0) + a_s * (1.0 - q1)
        n = dg_S / step1  # first-order guess: steps shrink, so it undershoots
        if n * max(-lf, -ls) < 1e-3:
            return n  # a small fraction of a saturation length: linear to 5e-4 (relative)
        for _ in range(30):
            ef = math.exp(n * lf)
            es = math.exp(n * ls)
            h = a_f * (1.0 - ef) + a_s * (1.0 - es) - dg_S
            dh = -a_f * lf * ef - a_s * ls * es
            if dh == 0.0:
                break
            dn = h / dh
            n -= dn
            if abs(dn) <= 1e-4 * max(1.0, n):
                break
        return max(n, 0.0)
    # RRAM: x = (g - g_min) / window; pot dx/dn = c e^{-nl x}, dep d(1-x)/dn = c e^{-nl (1-x)}
    w = pn.rram_g_max_S - pn.rram_g_min_S
    x = (x0 - pn.rram_g_min_S) / w
    x_end = x + dg_S / w
    at_bound = x_end <= 0.0 or x_end >= 1.0
    x_end = min(max(x_end, 0.0), 1.0)
    if polarity > 0:
        c = q0 * pn.rram_dg_pot_S / w
        nl = pn.rram_nl_pot
        y0, y1 = x, x_end
    else:
        c = q0 * pn.rram_dg_dep_S / w
        nl = pn.rram_nl_dep
        y0, y1 = 1.0 - x, 1.0 - x_end
    if c <= 0.0:
        return np.inf
    if nl == 0.0:
        n = (y1 - y0) / c
    else:
        n = (math.exp(nl * y1) - math.exp(nl * y0)) / (nl * c)
    # a target on the window's bound within one step: one pulse, clipped there, reaches it
    return max(n, 1.0) if at_bound else n


@numba.njit(cache=True, inline="always")
def nominal_train(m, levels, positions, abrupt, pn, x0, x1, count, polarity, amplitude_V, q0, q1):
    """The state a *nominal* cell (parameters ``pn``, factors ``q0, q1`` of
    :func:`pulse_factors` at ``pn``) reaches after ``count`` noiseless pulses: what a
    controller that knows only the card and the pulses it applied believes.  SNO in closed
    form, RRAM pulse by pulse; spin the expected wall position (a switch with probability
    ``q0`` per pulse), which need not be a whole position."""
    if count <= 0:
        return x0, x1
    if m == P.MODEL_SNO:
        y0, y1, _ = P.sno_train(pn, x0, x1, count, polarity, amplitude_V, 0.0, q0, q1)
        return y0, y1
    if m == P.MODEL_SPIN:
        last = positions - 1.0
        x = x0 + (q0 * count if polarity > 0 else -q0 * count)
        return (0.0 if x < 0.0 else (last if x > last else x)), x1
    for _ in range(count):
        x0, x1 = P.pulse(
            m, levels, positions, abrupt, pn, x0, x1, polarity, amplitude_V, q0, q1, 1.0, 0.0
        )
    return x0, x1


@numba.njit(cache=True, inline="always")
def state_reading(m, positions, pn, x0, x1, g_S):
    """A believed state ``(x0, x1)`` moved to present the read conductance ``g_S`` under the
    nominal card: SNO moves its fast reservoir (where programming acts), then the slow one if
    the fast one is at a bound; RRAM's state is its conductance; spin the (fractional) wall
    position.  Unchanged where the read equals what the state presents."""
    g_lo, g_hi = P.window(m, pn)
    g = min(max(g_S, g_lo), g_hi)
    if m == P.MODEL_RRAM:
        return g, x1
    if m == P.MODEL_SPIN:
        return (g - pn.spin_g_ap_S) / (pn.spin_g_p_S - pn.spin_g_ap_S) * (positions - 1.0), x1
    d = (P.conductance(m, positions, pn, x0, x1) - g) / pn.sno_g0_S  # dopant the read says more
    if d == 0.0:
        return x0, x1
    y0 = min(max(x0 + d / pn.sno_amp_fast, 0.0), 1.0)
    rest = d - (y0 - x0) * pn.sno_amp_fast
    y1 = min(max(x1 + rest / pn.sno_amp_slow, 0.0), 1.0) if pn.sno_amp_slow > 0.0 else x1
    return y0, y1
