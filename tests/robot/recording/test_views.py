"""Every series a recording logs is shown by a view of its blueprint (a series no view shows is
one a Rerun user never sees without building the view by hand): the Gymnasium wrapper's
recordings of both robots and ``hpam solve --rrd``."""

import warnings

import pytest


def _views_and_series(path):
    """(views as (class, origin, queries), entity paths that hold Scalars)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        series = {str(c.entity_path).strip("/") for c in reader.stream().to_chunks()
                  if "Scalars:scalars" in c.to_record_batch().schema.names}
    views, queries = {}, {}
    for bp in reader.blueprints():
        for c in reader.stream(store=bp).to_chunks():
            rb = c.to_record_batch()
            ent = str(c.entity_path)
            for name in rb.schema.names:
                if name not in ("ViewBlueprint:class_identifier", "ViewBlueprint:space_origin",
                                "ViewContents:query"):
                    continue  # (time columns do not convert to Python: nanoseconds)
                v = rb.column(name).to_pylist()[0]
                if name == "ViewBlueprint:class_identifier":
                    views.setdefault(ent, {})["class"] = v[0]
                elif name == "ViewBlueprint:space_origin":
                    views.setdefault(ent, {})["origin"] = v[0].strip("/")
                elif name == "ViewContents:query":
                    queries[ent.rsplit("/", 1)[0]] = v  # .../view/<id>/ViewContents
    out = [(v.get("class"), v.get("origin", ""), queries.get(ent, [])) for ent, v in views.items()]
    return out, series


def _shows(origin: str, queries: list[str], entity: str) -> bool:
    for q in queries:
        q = q.lstrip("+ ").replace("$origin", origin).strip("/")
        if q.endswith("/**"):
            base = q[:-3].rstrip("/")
            if entity == base or entity.startswith(base + "/") or base == "":
                return True
        elif entity == q:
            return True
    return False


def _assert_all_shown(path):
    views, series = _views_and_series(path)
    plots = [(o, q) for cls, o, q in views if cls == "TimeSeries"]
    assert series and plots
    hidden = sorted(e for e in series if not any(_shows(o, q, e) for o, q in plots))
    assert hidden == [], f"series no view shows: {hidden}"
    return series


def test_the_view_matcher():
    assert _shows("actions", ["$origin/**"], "actions")
    assert _shows("muscles", ["muscles/force_n"], "muscles/force_n")
    assert not _shows("muscles", ["muscles/force_n"], "muscles/eps")
    assert not _shows("reward", ["$origin/**"], "rewards")


@pytest.mark.parametrize("env_id", ["hpam/Worm-v0", "hpam/Arm-v1"])
def test_every_series_of_an_env_recording_is_in_a_view(env_id, tmp_path):
    import gymnasium as gym

    import hpam_robot  # noqa: F401 (registers the envs)
    from hpam_robot.recording import RecordRerun

    kw = {"n_segments": 2} if "Worm" in env_id else {"n_segments": 1}
    env = RecordRerun(gym.make(env_id, **kw), tmp_path / "ep.rrd")
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    env.close()
    series = _assert_all_shown(env.paths[0])
    assert {"actions", "reward", "muscles/force_n", "muscles/pressure_kpa"} <= series


def test_every_series_of_a_solve_recording_is_in_a_view(tmp_path):
    from hpam_core import preset, sweep
    from hpam_core.drawing.recording import record_sweep

    s = sweep(preset("table1-a90").with_(n_joints=10), 50.0, 3, keep_joints=True)
    series = _assert_all_shown(record_sweep(s, tmp_path / "s.rrd"))
    assert {"plots/force_n", "plots/eps"} <= series
