"""``hpam view MODEL``, the ``hpam`` sub-command that hpam_robot adds through the
``hpam.commands`` entry-point group (``name = "module:add_parser"``; hpam_core's command line
never imports hpam_robot).

``hpam view MODEL``: open a robot model in MuJoCo's interactive viewer with working muscles
(the in-engine actuator; the muscles' controls are pressure commands in kPa, their activations
the chamber pressures). MODEL is an MJCF file or the name of a shipped model, ``worm`` or
``arm``: ``models/<name>.xml`` of a source checkout, or, where the package is installed without
its checkout, the same model built from the robot's builder (``model_spec``: what the shipped file
holds, so nothing is installed outside the package and ``--user``/``--prefix`` installs work).
"""

from __future__ import annotations

import argparse
from pathlib import Path

SHIPPED_MODELS = ("worm", "arm")


def shipped_models_dir() -> Path | None:
    """``models/`` of a source checkout (next to the package), or None when installed."""
    cand = Path(__file__).resolve().parents[2] / "models"
    return cand if (cand / "worm.xml").is_file() else None


def _is_shipped_name(model: str) -> bool:
    return model in SHIPPED_MODELS and not Path(model).exists()


def model_path(model: str) -> Path | None:
    """The MJCF file of ``model`` (a path, or a shipped model's name); None for a shipped model
    outside a source checkout (it is built instead); ValueError if there is no such model."""
    if _is_shipped_name(model):
        root = shipped_models_dir()
        return None if root is None else root / f"{model}.xml"
    path = Path(model)
    if not path.is_file():
        raise ValueError(f"model {model!r} is neither an MJCF file nor one of {SHIPPED_MODELS}")
    return path


def load_model(model: str):
    """Compile ``model`` with the hpam plugin registered; ValueError with MuJoCo's message."""
    import mujoco

    from ..actuation.plugin import load

    load()  # registers the hpam.muscle plugin

    path = model_path(model)
    if path is None:  # a shipped model, installed without the checkout's models/
        from importlib import import_module

        builder = import_module(f"{__package__}.{model}")
        return Path(f"<built {model} model>"), builder.model_spec().compile()
    try:
        return path, mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ValueError(f"cannot load {path}: {exc}") from None


def add_view_parser(sub) -> None:
    p = sub.add_parser("view", help="open a robot model in MuJoCo's viewer (muscle controls in "
                       "kPa)")
    p.add_argument("model", help="MJCF file, or a shipped model: worm, arm")
    p.set_defaults(func=run_view)


def run_view(args: argparse.Namespace) -> int:
    import mujoco

    from hpam_core.cli.commands.replay import has_display

    path, m = load_model(args.model)
    n_mus = sum(m.actuator_plugin[i] >= 0 and m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_TENDON
                for i in range(m.nu))
    print(f"{path}: {m.nbody} bodies, {m.nu} actuators ({n_mus} in-engine muscles; controls = "
          f"commanded pressure, kPa)")
    if not has_display():
        raise ValueError("no display here (DISPLAY/WAYLAND_DISPLAY unset): MuJoCo's viewer needs "
                         "a screen; run `hpam view` on a machine with one")
    import mujoco.viewer

    mujoco.viewer.launch(m)
    return 0


__all__ = ["SHIPPED_MODELS", "add_view_parser", "load_model", "model_path", "shipped_models_dir"]
