"""The learning code makes the env a run or a caller names, an older version on purpose too,
without Gymnasium's "out of date" warning (on main ``EvalSpec.make_env``, ``make_training_vec``,
``make_gait_vec`` and ``hpam eval``'s probe called ``gymnasium.make`` directly: every evaluation
of a committed v0 policy warned), and its defaults are the newest versions."""

import inspect
import re
import warnings

import pytest

from hpam_robot.envs import ENV_IDS
from hpam_robot.learning.baselines import make_gait_vec
from hpam_robot.learning.evaluation import EvalSpec
from hpam_robot.learning.sb3_vec import make_training_vec


def newest(kind: str) -> str:
    ids = [i for i in ENV_IDS if i.startswith(f"hpam/{kind}-v")]
    return max(ids, key=lambda i: int(re.search(r"-v(\d+)$", i).group(1)))


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails (the ini's filter is overridden)
        yield


def test_a_run_on_an_older_env_is_evaluated_without_the_out_of_date_warning(no_warnings):
    env = EvalSpec("hpam/Worm-v0", {"n_segments": 2}, clock_periods_s=(1.0,)).make_env()
    env.reset(seed=0)
    env.close()
    env = EvalSpec("hpam/Arm-v0", {"n_segments": 1}, incremental_step=0.1).make_env()
    env.close()


def test_training_and_baseline_vector_envs_of_an_older_version_do_not_warn(no_warnings):
    venv, mode = make_training_vec("hpam/Arm-v0", 2, n_segments=1)
    assert mode == "vector_entry_point"
    venv.close()
    venv, mode = make_training_vec("hpam/Worm-v1", 2, randomize={"friction": (0.5, 0.7)},
                                   n_segments=2)
    assert mode == "sync"
    venv.close()
    venv = make_gait_vec(2, True, "hpam/Worm-v0", n_segments=2)
    venv.reset(seed=0)
    venv.close()


def test_the_defaults_are_the_newest_versions():
    assert newest("Worm") == "hpam/Worm-v2" and newest("Arm") == "hpam/Arm-v2"
    default = inspect.signature(make_gait_vec).parameters["env_id"].default
    assert default == newest("Worm")


def test_gymnasium_still_warns_for_an_older_id_made_directly():
    import gymnasium as gym

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        gym.make("hpam/Arm-v0", n_segments=1).close()
    assert any("out of date" in str(w.message) for w in seen)  # the filter is local


@pytest.mark.parametrize("script, kind", [("train_worm.py", "Worm"), ("train_arm.py", "Arm")])
def test_the_training_scripts_default_to_the_newest_env(script, kind):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "examples" / script
    spec = importlib.util.spec_from_file_location(f"_example_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # defines parse(); trains nothing
    assert mod.parse([]).env == newest(kind)
