"""The model spec (design + fiber law + pipe, apart from the method) and the fiber laws."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from hpam_core import (
    Inextensible,
    LinearElastic,
    ModelSpec,
    Superelastic,
    max_contraction,
    paper_design,
    preset,
    pressure_cycle,
    solve,
    sweep,
)
from hpam_core.maps import MapSpec
from hpam_core.model.fiber import fiber_law_from_dict
from hpam_core.model.spec import as_spec
from hpam_core.table import table_filename

A60 = preset("table1-a60")
E = A60.fiber_modulus_mpa


# ---- the superelastic law alone ----------------------------------------------------------------

def test_superelastic_law_is_linear_below_its_plateau_and_its_energy_is_consistent():
    law = Superelastic()
    s = np.linspace(-200.0, law.loading_plateau_mpa - law.corner_mpa, 50)
    assert np.array_equal(law.strain(s, E), s / E)  # exactly the linear law
    # on the plateau: the transformation strain at nearly constant stress
    top = law.loading_plateau_mpa + law.plateau_rise_mpa + law.corner_mpa
    assert law.strain(top, E) == pytest.approx(top / E + law.transformation_strain, rel=1e-12)
    # de/dsigma and d(complementary)/dsigma = e against central differences, on every branch
    h = 1e-4
    for lw in (law, law.after(np.linspace(300.0, 420.0, 29))):
        sig = np.linspace(-50.0, 1200.0, 29)
        e = lw.strain(sig, E)
        fd = (lw.complementary(sig + h, E) - lw.complementary(sig - h, E)) / (2 * h)
        np.testing.assert_allclose(fd, e, rtol=1e-6, atol=1e-10)
        de = (lw.strain(sig + h, E) - lw.strain(sig - h, E)) / (2 * h)
        np.testing.assert_allclose(de, lw.dstrain(sig, E), rtol=1e-5, atol=1e-9)
        assert np.all(np.diff(lw.strain(sig, E)) > 0)
    # the history: a link that transformed unloads at the lower plateau, not at the upper
    full = law.after(np.full(29, 500.0))
    mid = 0.5 * (law.loading_plateau_mpa + law.unloading_plateau_mpa)
    assert np.all(full.fraction(np.full(29, mid)) == 1.0)  # still martensite between plateaus
    assert np.all(law.fraction(np.full(29, mid)) == 0.0)  # a virgin wire: still austenite
    assert np.all(full.fraction(np.full(29, law.unloading_plateau_mpa - 5.0)) == 0.0)


def test_fiber_law_fields_are_checked_by_name():
    with pytest.raises(ValueError, match="unloading_plateau_mpa"):
        Superelastic(unloading_plateau_mpa=500.0)
    with pytest.raises(ValueError, match="transformation_strain"):
        Superelastic(transformation_strain=-0.01)
    with pytest.raises(ValueError, match="strength_mpa"):
        LinearElastic(strength_mpa=float("nan"))
    with pytest.raises(ValueError, match="fiber law"):
        fiber_law_from_dict({"law": "rubber"})
    for law in (Inextensible(), LinearElastic(), Superelastic(), Superelastic().after(
            np.full(29, 400.0))):
        assert fiber_law_from_dict(law.to_dict()) == law


# ---- the spec: identity and keys ----------------------------------------------------------------

def test_equal_specs_have_equal_keys_and_every_field_changes_the_key():
    base = ModelSpec(A60, Superelastic(), 40.0)
    same = ModelSpec(preset("table1-a60"), Superelastic(), 40)
    assert base == same and hash(base) == hash(same) and base.key() == same.key()
    variants = [
        dataclasses.replace(base, design=A60.with_(alpha_deg=61.0)),
        dataclasses.replace(base, design=A60.with_(stretch="paper")),  # the stretch measure
        dataclasses.replace(base, fiber=LinearElastic()),
        dataclasses.replace(base, fiber=Inextensible()),
        dataclasses.replace(base, pipe_radius_mm=41.0),
        dataclasses.replace(base, pipe_radius_mm=None),
    ]
    for f in ("loading_plateau_mpa", "unloading_plateau_mpa", "transformation_strain",
              "plateau_rise_mpa", "corner_mpa", "strength_mpa"):
        v = getattr(base.fiber, f)
        variants.append(dataclasses.replace(base, fiber=dataclasses.replace(
            base.fiber, **{f: v * 1.01 if f != "corner_mpa" else v * 0.99})))
    variants.append(dataclasses.replace(base, fiber=base.fiber.after(np.full(29, 400.0))))
    keys = {v.key() for v in variants} | {base.key()}
    assert len(keys) == len(variants) + 1
    assert ModelSpec.from_dict(base.to_dict()) == base
    # table names: the paper's model keeps its (shipped) names, each variant has its own
    res = {"n_p": 3, "n_eps": 4}
    assert table_filename(ModelSpec(A60), **res) == table_filename(A60, **res)
    names = {table_filename(v, **res) for v in variants if v.design == A60}
    assert len(names) == len([v for v in variants if v.design == A60])
    # the former options give the same names as the spec they map to
    assert table_filename(A60, options={"fiber_compliance": True}, **res) == \
        table_filename(ModelSpec(A60, LinearElastic()), **res)
    assert table_filename(A60, options={"pipe_radius_mm": 40.0}, **res) == \
        table_filename(ModelSpec(A60, pipe_radius_mm=40.0), **res)
    # maps: the model is part of the spec's key; the paper's model keeps the former key
    assert MapSpec().key() != MapSpec(fiber=Superelastic()).key() != MapSpec(
        pipe_radius_mm=40.0).key()
    assert MapSpec(options={"fiber_compliance": True}) == MapSpec(fiber=LinearElastic())
    assert "model" not in MapSpec().to_dict()


def test_spec_checks_its_fields():
    with pytest.raises(ValueError, match="pipe_radius_mm"):
        ModelSpec(A60, pipe_radius_mm=A60.r_mm)
    with pytest.raises(ValueError, match="fiber"):
        ModelSpec(A60, fiber="linear")
    with pytest.raises(ValueError, match="fiber_diameter_mm"):
        ModelSpec(A60.with_(fiber_diameter_mm=0.0), LinearElastic())
    with pytest.raises(ValueError, match="transformed"):
        ModelSpec(A60, Superelastic(transformed=(0.5,) * 3))


# ---- methods and specs ---------------------------------------------------------------------------

def test_a_method_that_cannot_solve_a_spec_refuses_it():
    for spec in (ModelSpec(A60, LinearElastic()), ModelSpec(A60, pipe_radius_mm=30.0),
                 ModelSpec(A60, Superelastic())):
        with pytest.raises(ValueError, match="slsqp"):
            solve(spec, 50.0, method="slsqp")
    # the former option form too: it used to run Newton and label the result "slsqp"
    with pytest.raises(ValueError, match="slsqp"), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        solve(A60, 50.0, method="slsqp", options={"pipe_radius_mm": 30.0})
    # options of another method are refused by name, the model is not an option any more
    with pytest.raises(ValueError, match="jac"):
        solve(A60, 50.0, options={"jac": "exact"})
    with pytest.raises(ValueError, match="linalg"):
        solve(A60, 50.0, method="slsqp", options={"linalg": "dense"})


def test_the_former_options_map_onto_the_spec_with_a_deprecation_warning():
    with pytest.warns(DeprecationWarning, match="ModelSpec"):
        old = solve(A60, 50.0, eps=0.1, options={"fiber_compliance": True})
    new = solve(ModelSpec(A60, LinearElastic()), 50.0, eps=0.1)
    assert old.force_n == new.force_n and np.array_equal(old.joints, new.joints)
    assert new.fiber_law == "linear" and new.fiber_compliance and new.model == ModelSpec(
        A60, LinearElastic())
    spec, rest = as_spec(A60, {"pipe_radius_mm": 30.0, "tol": 1e-8}, warn=False)
    assert spec == ModelSpec(A60, pipe_radius_mm=30.0) and rest == {"tol": 1e-8}
    with pytest.raises(ValueError, match="conflicts"):
        as_spec(ModelSpec(A60, pipe_radius_mm=31.0), {"pipe_radius_mm": 30.0})


# ---- the superelastic fiber in the solver ----------------------------------------------------------

def test_superelastic_below_its_plateau_equals_the_linear_fiber():
    p = 5.0  # fiber stress ~ 100-200 MPa: below the 379 MPa plateau everywhere
    lin = solve(ModelSpec(A60, LinearElastic()), p, eps=0.05)
    sup = solve(ModelSpec(A60, Superelastic()), p, eps=0.05)
    assert lin.success and sup.success and sup.fiber_law == "superelastic"
    assert sup.fiber_stress_mpa < Superelastic().loading_plateau_mpa - 10.0
    assert sup.force_n == pytest.approx(lin.force_n, rel=1e-9)
    np.testing.assert_allclose(sup.joints, lin.joints, atol=1e-8)
    assert np.all(sup.fiber_transformed == 0.0)
    # the free contraction too, and a sweep reports the stress at every point
    s = sweep(ModelSpec(A60, Superelastic()), p, 4)
    ls = sweep(ModelSpec(A60, LinearElastic()), p, 4)
    np.testing.assert_allclose(s.force_n, ls.force_n, rtol=1e-8)
    np.testing.assert_allclose(s.fiber_stress_mpa, ls.fiber_stress_mpa, rtol=1e-8)
    assert not np.any(s.fiber_overstressed)


def test_the_plateau_caps_the_fiber_stress_and_the_strength_is_flagged():
    law = Superelastic()
    band = (law.loading_plateau_mpa - law.corner_mpa,
            law.loading_plateau_mpa + law.plateau_rise_mpa + law.corner_mpa)
    # the law: any strain along the plateau (from its start to the transformation strain
    # beyond) is carried at a stress inside the plateau band, where the linear law rises by E e_T
    e = np.linspace(law.loading_plateau_mpa / E, law.loading_plateau_mpa / E
                    + law.transformation_strain, 41)
    lo, hi = np.zeros_like(e), np.full_like(e, 2000.0)
    for _ in range(80):  # sigma(e) by bisection of the increasing e(sigma)
        mid = 0.5 * (lo + hi)
        up = law.strain(mid, E) >= e
        hi, lo = np.where(up, mid, hi), np.where(up, lo, mid)
    assert np.all((hi >= band[0] - 1e-9) & (hi <= band[1] + 1e-9))
    assert E * e[-1] > band[1] + 3000.0  # what the linear fiber would carry at that strain
    # the solver: at 22 kPa the free muscle's fibers start to transform; the links on the
    # plateau sit in the band and every link obeys the law (Green strain from the joints)
    sup = max_contraction(ModelSpec(A60, law), 22.0)
    assert sup.success
    nl = A60.n_joints - 1
    sigma = sup.multipliers[:nl] / (A60.n_fibers * np.pi * A60.fiber_diameter_mm ** 2 / 4)
    xi = sup.fiber_transformed
    on = (xi > 0) & (xi < 1)
    assert np.any(on)
    assert np.all((sigma[on] >= band[0] - 1e-9) & (sigma[on] <= band[1] + 1e-9))
    ln = np.linalg.norm(np.diff(sup.joints, axis=0), axis=1)
    L = A60.link_mm
    np.testing.assert_allclose((ln ** 2 - L ** 2) / (2 * L ** 2), law.strain(sigma, E),
                               rtol=1e-6, atol=1e-10)
    # the 50 kPa point at eps = 0: the strength is exceeded and the result says so
    with pytest.warns(UserWarning, match="exceeds"):
        r0 = solve(ModelSpec(A60, LinearElastic()), 50.0, eps=0.0)
    assert r0.fiber_overstressed and r0.fiber_stress_mpa > LinearElastic().strength_mpa
    weak = solve(ModelSpec(A60, Inextensible(strength_mpa=100.0)), 5.0, eps=0.1)
    strong = solve(A60, 5.0, eps=0.1)
    assert weak.fiber_overstressed and not strong.fiber_overstressed
    assert weak.fiber_stress_mpa == strong.fiber_stress_mpa


def test_a_pressure_cycle_has_hysteresis_with_a_superelastic_fiber_only():
    d = A60.with_(n_joints=12)
    ps = [5.0, 15.0, 25.0, 35.0]
    sup = pressure_cycle(ModelSpec(d, Superelastic()), ps)
    lin = pressure_cycle(ModelSpec(d, LinearElastic()), ps)
    assert list(sup.p_kpa) == [5.0, 15.0, 25.0, 35.0, 25.0, 15.0, 5.0]
    up = dict(zip(sup.p_kpa[:4], sup.eps_max[:4]))
    down = dict(zip(sup.p_kpa[4:], sup.eps_max[4:]))
    # linear: the same equilibria both ways; superelastic: transformed on the way up (at 25
    # and 35 kPa), it contracts less on the way down until the lower plateau is passed
    np.testing.assert_allclose(lin.eps_max[4:], lin.eps_max[2::-1], rtol=1e-9)
    assert sup.transformed[3] > 0.5 and sup.transformed[0] == 0.0
    assert down[15.0] < up[15.0] - 0.01
    assert down[5.0] == pytest.approx(up[5.0], abs=1e-6)  # reverted below the lower plateau


def test_a_design_is_its_plain_spec_everywhere():
    d = paper_design(2.0, 30.0, fiber_bending=False)
    a = solve(d, 10.0)
    b = solve(ModelSpec(d), 10.0)
    assert a.eps == b.eps and a.model == ModelSpec(d) and a.fiber_law == "inextensible"
    s = sweep(d, 10.0, 3)
    assert s.model == ModelSpec(d) and s.fiber_stress_mpa.shape == (3,)


def test_a_table_of_a_spec_holds_its_fiber_stresses_and_is_cached_under_its_key(
        tmp_path, monkeypatch):
    from concurrent.futures import ThreadPoolExecutor

    from hpam_core.table import get_table

    monkeypatch.setenv("HPAM_CACHE_DIR", str(tmp_path))
    d = A60.with_(n_joints=12)
    spec = ModelSpec(d, Superelastic())
    res = {"n_p": 3, "n_eps": 4}
    with ThreadPoolExecutor(max_workers=1) as ex:
        t = get_table(spec, executor=ex, **res)
        lin = get_table(ModelSpec(d, LinearElastic()), executor=ex, **res)
    assert t.model == spec and t.fiber_law == "superelastic" and lin.fiber_compliance
    assert (tmp_path / table_filename(spec, **res)).is_file()
    assert get_table(spec, **res).content_hash == t.content_hash  # a cache hit
    # a node of the table: the direct solve's stress
    k, i = 2, 1
    p = t.p_nodes_kpa[k]
    eps = t.u_nodes[i] ** 2 * t.eps_max_nodes[k]
    direct = solve(spec, p, eps=eps)
    assert t.fiber_stress_nodes[k, i] == pytest.approx(direct.fiber_stress_mpa, rel=1e-6)
    assert t.fiber_stress_mpa(eps, p) == pytest.approx(direct.fiber_stress_mpa, rel=1e-6)
    assert not np.allclose(t.fiber_stress_nodes, lin.fiber_stress_nodes)
