"""Chamber gas and ISO 6358 valve flow against closed forms (hpam_robot.actuation.pneumatics)."""

import math

import numpy as np
import pytest

from hpam_robot.actuation import pneumatics as pn

V_M3 = 100e-6  # a rigid 100 cm^3 chamber (the muscle's volume is 84-126 cm^3)


def _integrate(cfg, p0_pa, command, t_end_s, dt_s, stop=lambda p: False):
    """Explicit Euler (the bank's scheme) of dP/dt of a rigid chamber; returns t, P arrays."""
    src, gain = pn.source_and_gain(cfg, command)
    ps, ts = [p0_pa], [0.0]
    p = p0_pa
    for i in range(round(t_end_s / dt_s)):
        q = pn.net_inflow_kg_s(p, src, gain, cfg.critical_ratio, cfg.linear_slope)
        p = p + dt_s * float(pn.pressure_rate_pa_s(p, V_M3, 0.0, 0.0, 0.0, q, cfg.rt_j_kg,
                                                   cfg.polytropic_n))
        ps.append(p)
        ts.append((i + 1) * dt_s)
        if stop(p):
            break
    return np.array(ts), np.array(ps)


def test_flow_matches_the_catalogue_worked_example():
    # SMC front matter: C = 2 dm^3/(s bar), b = 0.3, P1 = 0.5 MPa abs, P2 = 0.4 MPa abs, 20 C:
    # max flow 600 dm^3/min (ANR), flow ratio 0.7 at r = 0.8
    gain = 2 * pn.DM3_S_BAR * pn.RHO0_KG_M3
    q_choked = pn.mass_flow_kg_s(5e5, 1e5, gain, 0.3)
    assert q_choked == pytest.approx(600e-3 / 60 * pn.RHO0_KG_M3, rel=1e-12)
    ratio = pn.mass_flow_kg_s(5e5, 4e5, gain, 0.3) / q_choked
    assert ratio == pytest.approx(0.7, abs=1e-3)


def test_flow_function_is_continuous_and_monotone():
    for b in (0.0, 0.3, 0.5):
        r = np.linspace(0.0, 1.0, 200001)
        phi = pn.flow_function(r, b)
        assert phi[0] == 1.0 and phi[-1] == 0.0
        assert np.all(np.diff(phi) <= 0.0)
        assert np.max(np.abs(np.diff(phi))) < 1e-2  # no jump at b or at R_LINEAR
        # the linear end changes the elliptic law only above R_LINEAR
        s = (r - b) / (1 - b)
        ell = np.sqrt(np.maximum(1 - s * s, 0))
        keep = (r > b) & (r < pn.R_LINEAR)
        assert np.array_equal(phi[keep], ell[keep])


def test_reverse_flow_is_the_mirror():
    g, b = 1e-8, 0.3
    p, s = np.array([1.2e5, 3e5]), np.array([3e5, 1.2e5])
    q = pn.net_inflow_kg_s(p, s, g, b)
    assert q[0] > 0 and q[1] < 0 and q[0] == -q[1]
    assert pn.net_inflow_kg_s(2e5, 2e5, g, b) == 0.0


def test_isothermal_choked_fill_is_linear_in_time_until_the_critical_ratio():
    cfg = pn.GasConfig(command="valve", supply_kpa=600.0)
    ps_pa = (cfg.supply_kpa + cfg.atmosphere_kpa) * 1e3
    p0 = cfg.atmosphere_kpa * 1e3
    rate = cfg.rt_j_kg * cfg.flow_gain_kg_s_pa * ps_pa / V_M3  # closed form, Pa/s
    t_crit = (cfg.critical_ratio * ps_pa - p0) / rate
    t, p = _integrate(cfg, p0, 1.0, 0.99 * t_crit, t_crit / 2000)
    exact = p0 + rate * t
    assert np.max(np.abs(p - exact) / exact) <= 1e-3
    assert np.max(np.abs(p - exact) / exact) < 1e-12  # Euler is exact on a constant rate
    # past the critical ratio the flow turns subsonic: slower than the line
    t2, p2 = _integrate(cfg, p0, 1.0, 3.0 * t_crit, t_crit / 2000)
    assert p2[-1] < p0 + rate * t2[-1] - 1e3


def test_choked_vent_decays_exponentially():
    cfg = pn.GasConfig(command="valve", supply_kpa=600.0)
    p0 = (600.0 + cfg.atmosphere_kpa) * 1e3
    pa = cfg.atmosphere_kpa * 1e3
    k = cfg.rt_j_kg * cfg.flow_gain_kg_s_pa / V_M3  # 1/s: dP/dt = -k P while choked
    t_crit = math.log(p0 * cfg.critical_ratio / pa) / k
    t, p = _integrate(cfg, p0, -1.0, 0.99 * t_crit, t_crit / 4000)
    exact = p0 * np.exp(-k * t)
    assert np.max(np.abs(p - exact) / exact) <= 1e-3


@pytest.mark.parametrize("direction", ["fill", "vent"])
def test_subsonic_fill_and_vent_follow_the_closed_forms_at_b_zero(direction):
    # b = 0: the elliptic law all the way, dP/dt = w Ps sqrt(1 - (P/Ps)^2) (fill, P = Ps sin) and
    # dP/dt = -w sqrt(P^2 - Pa^2) (vent, P = Pa cosh), w = R T C rho0 / V
    cfg = pn.GasConfig(command="regulator", critical_ratio=0.0)
    pa = cfg.atmosphere_kpa * 1e3
    w = cfg.rt_j_kg * cfg.flow_gain_kg_s_pa / V_M3
    if direction == "fill":
        p_set_kpa = 50.0
        ps = (p_set_kpa + cfg.atmosphere_kpa) * 1e3
        a0 = math.asin(pa / ps)
        t_end = (math.asin(0.99 * ps / ps) - a0) / w
        t, p = _integrate(cfg, pa, p_set_kpa, t_end, t_end / 4000)
        exact = ps * np.sin(w * t + a0)
    else:
        p0 = (50.0 + cfg.atmosphere_kpa) * 1e3
        c0 = math.acosh(p0 / pa)
        t_end = (c0 - math.acosh(1.0 / 0.99)) / w
        t, p = _integrate(cfg, p0, 0.0, t_end, t_end / 4000)
        exact = pa * np.cosh(c0 - w * t)
    assert np.max(np.abs(p - exact) / exact) <= 1e-3
    # and relative to the pressure change of the run (the gauge scale)
    assert np.max(np.abs(p - exact)) <= 1e-3 * abs(exact[0] - exact[-1])


def test_closed_polytropic_chamber_keeps_p_v_to_the_n():
    # no flow, a volume swept V(t) = V0 (1 + 0.5 sin): P V^n stays constant
    for n in (1.0, 1.4):
        v0, p0, dt = 100e-6, 150e3, 1e-6
        p, s = p0, 0.0
        for i in range(20000):
            t = i * dt
            tm = t + 0.5 * dt  # midpoint rule for the exact dV/dt of the step
            v = v0 * (1 + 0.5 * math.sin(50 * tm))
            dv = v0 * 0.5 * 50 * math.cos(50 * tm)
            pm = p + 0.5 * dt * float(pn.pressure_rate_pa_s(p, v, dv, 1.0, 0.0, 0.0, 1.0, n))
            p = p + dt * float(pn.pressure_rate_pa_s(pm, v, dv, 1.0, 0.0, 0.0, 1.0, n))
            s = t + dt
        v_end = v0 * (1 + 0.5 * math.sin(50 * s))
        assert p * v_end**n == pytest.approx(p0 * v0**n, rel=1e-6)


def test_membrane_compliance_slows_the_fill():
    # dV/dP > 0 adds n P dV/dP to the volume the inflow must pressurise
    q, rt = 1e-3, 8.4e4
    stiff = pn.pressure_rate_pa_s(2e5, 1e-4, 0.0, 0.0, 0.0, q, rt)
    soft = pn.pressure_rate_pa_s(2e5, 1e-4, 0.0, 0.0, 1e-10, q, rt)
    assert soft == pytest.approx(stiff * 1e-4 / (1e-4 + 2e5 * 1e-10), rel=1e-14)


@pytest.mark.parametrize(("field", "value"), [
    ("command", "open"), ("sonic_conductance_dm3_s_bar", 0.0), ("critical_ratio", 1.0),
    ("supply_kpa", -1.0), ("temperature_k", float("nan")), ("tube_volume_cm3", -1.0),
    ("polytropic_n", 1.6), ("atmosphere_kpa", True),
])
def test_bad_gas_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        pn.GasConfig(**{field: value})
