"""Force tables on disk: the file format (.npz, no pickles, a content hash over metadata and
arrays, a format version) and atomic saves. Where tables live (shipped, cache) is
:mod:`.cache`.

It works on a table's metadata and arrays: :func:`read_table` returns them checked, and
:meth:`.container.ForceTable.load` (:func:`.container.load_table`) makes the table of them; this
module never imports the container."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..infra.atomic import atomic_write
from ..model.design import MuscleDesign

FORMAT_VERSION = 1


def content_hash(meta: dict, arrays: dict[str, np.ndarray]) -> str:
    """sha256 (32 hex digits) of the metadata (without its own hash) and the arrays."""
    h = hashlib.sha256()
    h.update(json.dumps({k: v for k, v in meta.items() if k != "content_hash"},
                        sort_keys=True, separators=(",", ":")).encode())
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:32]


def design_summary(d: MuscleDesign) -> str:
    """One line: the design's geometry, N and whether the fiber bends."""
    return (f"r={d.r_mm:g} mm, h_max={d.h_max_mm:g} mm, alpha={d.alpha_deg:g} deg, "
            f"t={d.t_mm:g} mm, N={d.n_joints}, bending={'on' if d.has_bending else 'off'}")


def save_table(table, path) -> Path:
    """Write ``table`` (a :class:`.container.ForceTable`: its ``meta`` and ``_arrays()``) to
    ``path`` (.npz; no pickled objects) atomically: a temporary file in the same directory, then
    ``os.replace``. Returns the path."""
    path = Path(path)
    meta = dict(table.meta)
    meta["content_hash"] = content_hash(table.meta, table._arrays())
    arrays = dict(table._arrays())
    arrays["meta_json"] = np.array(json.dumps(meta, sort_keys=True))
    with atomic_write(path) as f:
        np.savez_compressed(f, **arrays)
    return path


def read_table(path, design: MuscleDesign | None = None):
    """The content of a table file written by :func:`save_table`, checked: ``(design,
    p_kpa_max, p_scale_kpa, meta, arrays)``, the design rebuilt from the metadata and the arrays
    by name. Never unpickles (``allow_pickle=False``).

    Raises ValueError if the file is not a table, was written by another format version, its
    content hash does not match (corrupt or edited), or ``design`` is given and differs from
    the design the table was built for.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
    except FileNotFoundError:
        raise
    except IsADirectoryError:
        raise ValueError(f"{path} is a directory, not a force table (.npz file)") from None
    except OSError as exc:  # unreadable: as np.load's errors below
        raise ValueError(f"{path}: not a readable force table ({exc})") from None
    if magic != b"PK\x03\x04":  # np.load would try pickle and hint at allow_pickle
        raise ValueError(f"{path}: not a readable force table: not an .npz archive (a zip file, "
                         "which starts with PK)")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise
    except Exception as exc:  # noqa: BLE001 (zip, zlib or npy errors alike: not a table)
        raise ValueError(f"{path}: not a readable force table ({exc})") from None
    if "meta_json" not in arrays:
        raise ValueError(f"{path}: not a force table (no metadata)")
    try:
        meta = json.loads(str(arrays.pop("meta_json")))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: table metadata is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: table metadata is not a JSON object")
    fv = meta.get("format_version")
    if fv != FORMAT_VERSION:
        raise ValueError(
            f"{path}: table format version {fv!r}, this hpam reads version {FORMAT_VERSION}; "
            "rebuild the table (hpam table build)"
        )
    want = content_hash(meta, arrays)
    if meta.get("content_hash") != want:
        raise ValueError(f"{path}: content hash mismatch (file corrupt or modified)")
    try:
        tdesign = MuscleDesign.from_dict(meta["design"])
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f"{path}: table metadata has no valid design ({exc!r})") from None
    if design is not None and design.design_hash() != tdesign.design_hash():
        raise ValueError(
            f"{path}: table built for design {tdesign.design_hash()} "
            f"({design_summary(tdesign)}), not for {design.design_hash()} "
            f"({design_summary(design)})"
        )
    # a file whose hash matches may still be malformed (written by hand, or by a buggy tool):
    # every way its content can be wrong is a ValueError, so get_table rebuilds it
    try:
        res = meta["resolution"]
        p_kpa_max, p_scale_kpa = float(res["p_kpa_max"]), float(res["p_scale_kpa"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: table metadata has no valid resolution ({exc!r})") from None
    return tdesign, p_kpa_max, p_scale_kpa, meta, arrays

