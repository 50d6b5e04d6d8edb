"""A map on disk: one tidy Parquet table with its provenance, and the per-design cache.

Table (one row per design, pressure and point; ``pyarrow``, a dependency of hpam)
-------------------------------------------------------------------------------------------
- ``design_index`` (order of the designs given), ``design_hash`` (:meth:`MuscleDesign.design_hash`),
  the design's fields (``r_mm``, ``h_max_mm``, ``alpha_deg``, ``t_mm``, ``n_joints``,
  ``n_fibers``, ``fiber_diameter_mm``, ``fiber_modulus_mpa``, ``fiber_bending``, ``stretch``),
  ``h_over_r`` and ``design_json`` (the whole design, Ogden set included:
  ``MuscleDesign.from_dict(json.loads(...))`` rebuilds it);
- ``p_kpa``; ``point``: ``"max"`` (the maximum contraction, eps = eps_max) or ``"eps"`` (a
  requested contraction); ``eps``, ``eps_max``, ``reached``, ``force_n``, ``r_max_mm``,
  ``volume_mm3``, ``expansion``; ``ok`` and ``message`` (a failed solve says so); ``nit``
  (Newton iterations of the point), ``solves`` (equilibrium solves posed for that pressure).

The file's schema metadata ``hpam`` (JSON) holds the provenance: format version, package
version, the map spec with every solver setting in force, the spec key, counts of designs
evaluated and reused from the cache, the engine and the time. The rows depend only on the
designs and the spec (not on the engine), so maps from any engine compare equal.

Cache
-----
``<cache_dir>/spec-<MapSpec.key()>/<design_hash>.json``: one file per design, written (rename
into place) as soon as the design is done, so an interrupted map resumes where it stopped and a
repeated one only reads.

Every entry carries ``digest``: HMAC-SHA256 of its canonical JSON (sorted keys, the digest left
out) under the cache's own secret, ``<cache_dir>/.hpam-cache-secret`` (32 random bytes, made at
the first write, readable by its owner only). An entry is used only if its digest matches, its
design rebuilds to the hash it is filed under and its rows have the spec's count and fields;
anything else (a crash mid-write, a hand edit, a changed digit, another design under the same
hash, rows dropped, a broken structure) is recomputed, never used and never a traceback. The
secret makes a deliberate edit detectable too, by anyone who cannot read it; where it cannot be
made (a read-only cache shared by others) the digest is a plain SHA-256 and catches accidental
damage only. Entries of earlier versions (no digest) are recomputed once.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
import os
import secrets
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..infra.atomic import atomic_target
from ..model.design import MuscleDesign
from .evaluate import ROW_FIELDS, MapSpec

FORMAT_VERSION = 1
ARROW_HINT = "pip install 'pyarrow>=18' (a dependency of hpam: pip install . from a checkout)"

DESIGN_COLUMNS = ("r_mm", "h_max_mm", "alpha_deg", "t_mm", "n_joints", "n_fibers",
                  "fiber_diameter_mm", "fiber_modulus_mpa", "fiber_bending", "stretch")
COLUMNS = ("design_index", "design_hash") + DESIGN_COLUMNS + ("h_over_r", "design_json") + \
    ROW_FIELDS
_INT = {"design_index", "n_joints", "n_fibers", "nit", "solves"}
_BOOL = {"fiber_bending", "reached", "ok"}
_STR = {"design_hash", "stretch", "design_json", "point", "message"}


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError(f"design maps are stored with pyarrow: {ARROW_HINT}") from None
    return pa, pq


SECRET_NAME = ".hpam-cache-secret"


def cache_secret(root: Path, *, create: bool) -> bytes | None:
    """The cache's HMAC key (``root/.hpam-cache-secret``), made (mode 0600) when ``create`` and
    missing; None where it cannot be read or made (module docstring)."""
    p = Path(root) / SECRET_NAME
    for _ in range(2):
        try:
            key = bytes.fromhex(p.read_text().strip())
            return key if len(key) >= 16 else None
        except FileNotFoundError:
            if not create:
                return None
        except (OSError, ValueError):
            return None
        try:  # O_EXCL: of two builds starting at once, one writes and both then read it
            p.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            continue
        except OSError:
            return None
        with os.fdopen(fd, "w") as f:
            f.write(secrets.token_hex(32))
    return None


def entry_digest(record: dict, key: bytes | None) -> str:
    """``hmac-sha256:<hex>`` of the record's canonical JSON (``sha256:<hex>`` without a key)."""
    body = json.dumps({k: v for k, v in record.items() if k != "digest"}, sort_keys=True,
                      separators=(",", ":")).encode()
    if key is None:
        return "sha256:" + hashlib.sha256(body).hexdigest()
    return "hmac-sha256:" + hmac.new(key, body, hashlib.sha256).hexdigest()


def _valid_rows(rows, n_rows: int) -> bool:
    if not isinstance(rows, list) or len(rows) != n_rows:
        return False
    for row in rows:
        if not isinstance(row, dict) or not set(ROW_FIELDS) <= set(row):
            return False
        if row["point"] not in ("max", "eps") or not isinstance(row["message"], str):
            return False
        for k in ROW_FIELDS:
            v = row[k]
            if k in ("reached", "ok"):
                if not isinstance(v, bool):
                    return False
            elif k not in ("point", "message") and (isinstance(v, bool)
                                                    or not isinstance(v, (int, float))):
                return False
        if not math.isfinite(row["p_kpa"]):
            return False
    return True


class DesignCache:
    """Per-design results of one spec under ``root`` (see the module docstring)."""

    def __init__(self, root, spec: MapSpec):
        self.root = Path(root).expanduser()
        self.dir = self.root / f"spec-{spec.key()}"
        self.n_rows = len(spec.p_kpa) * (1 + len(spec.eps))
        self._key: bytes | None = None
        self._key_read = False

    def path(self, design_hash: str) -> Path:
        return self.dir / f"{design_hash}.json"

    def _secret(self, create: bool) -> bytes | None:
        if self._key is None and (create or not self._key_read):
            self._key = cache_secret(self.root, create=create)
            self._key_read = True
        return self._key

    def get(self, design_hash: str) -> dict | None:
        """The entry of ``design_hash`` if it is intact (module docstring), else None."""
        p = self.path(design_hash)
        try:
            rec = json.loads(p.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            return None  # half-written or corrupt: recompute
        try:
            if not (isinstance(rec, dict) and isinstance(rec.get("digest"), str)
                    and hmac.compare_digest(rec["digest"],
                                            entry_digest(rec, self._secret(False)))
                    and rec.get("design_hash") == design_hash
                    and MuscleDesign.from_dict(rec["design"]).design_hash() == design_hash
                    and _valid_rows(rec.get("rows"), self.n_rows)
                    and isinstance(rec.get("solves"), int)):
                return None
        except Exception:  # noqa: BLE001 (any malformed content: recompute, never a traceback)
            return None
        return rec

    def put(self, record: dict) -> None:
        rec = {**record, "digest": entry_digest(record, self._secret(True))}
        with atomic_target(self.path(record["design_hash"])) as tmp:
            tmp.write_text(json.dumps(rec, separators=(",", ":")))

    def __len__(self) -> int:
        return sum(1 for _ in self.dir.glob("*.json")) if self.dir.is_dir() else 0


def rows_to_columns(records: list[dict]) -> dict[str, np.ndarray]:
    """Tidy columns from per-design records (in the order given; ``design_index`` = position)."""
    cols: dict[str, list] = {c: [] for c in COLUMNS}
    for i, rec in enumerate(records):
        d = rec["design"]
        dj = json.dumps(d, sort_keys=True, separators=(",", ":"))
        for row in rec["rows"]:
            cols["design_index"].append(i)
            cols["design_hash"].append(rec["design_hash"])
            for c in DESIGN_COLUMNS:
                cols[c].append(d[c])
            cols["h_over_r"].append(d["h_max_mm"] / d["r_mm"])
            cols["design_json"].append(dj)
            for c in ROW_FIELDS:
                cols[c].append(row[c])
    out = {}
    for c, v in cols.items():
        if c in _STR:
            out[c] = np.array(v, dtype=object)
        elif c in _BOOL:
            out[c] = np.array(v, dtype=bool)
        elif c in _INT:
            out[c] = np.array(v, dtype=np.int64)
        else:
            out[c] = np.array(v, dtype=float)
    return out


@dataclass(frozen=True, eq=False)
class DesignMap:
    """A map in memory: tidy ``columns`` (name -> 1-D array, see the module docstring) and
    ``meta`` (provenance)."""

    columns: dict
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.columns["design_index"].size)

    @property
    def n_designs(self) -> int:
        return int(np.unique(self.columns["design_index"]).size)

    def where(self, **equal) -> dict[str, np.ndarray]:
        """Columns of the rows whose columns equal the given values, e.g.
        ``where(point="eps", eps=0.05, p_kpa=50)`` (floats compared to 1e-12 relative)."""
        mask = np.ones(len(self), dtype=bool)
        for k, v in equal.items():
            if k not in self.columns:
                raise ValueError(f"unknown map column {k!r}; valid: {list(self.columns)}")
            col = self.columns[k]
            if col.dtype.kind == "f":
                mask &= np.isclose(col, float(v), rtol=1e-12, atol=0.0)
            else:
                mask &= col == v
        return {k: c[mask] for k, c in self.columns.items()}

    def designs(self) -> list[MuscleDesign]:
        """The designs of the map, in order."""
        _idx, first = np.unique(self.columns["design_index"], return_index=True)
        js = self.columns["design_json"][first]
        return [MuscleDesign.from_dict(json.loads(s)) for s in js]

    def equals(self, other: DesignMap) -> bool:
        """Same rows, value for value (NaN equal to NaN); provenance not compared."""
        if set(self.columns) != set(other.columns) or len(self) != len(other):
            return False
        for k, a in self.columns.items():
            b = other.columns[k]
            if a.dtype.kind == "f":
                if not np.array_equal(a, b, equal_nan=True):
                    return False
            elif not np.array_equal(a, b):
                return False
        return True

    # ---- Parquet ---------------------------------------------------------------------------
    def to_arrow(self):
        pa, _ = _pa()
        arrays = {}
        for c in COLUMNS:
            v = self.columns[c]
            arrays[c] = pa.array(v.tolist(), type=pa.string()) if c in _STR else pa.array(v)
        table = pa.table(arrays)
        meta = {"format_version": FORMAT_VERSION, **self.meta}
        return table.replace_schema_metadata({"hpam": json.dumps(meta, sort_keys=True)})

    def save(self, path) -> Path:
        """Write the map to ``path`` (Parquet) atomically. Returns the path."""
        _, pq = _pa()
        path = Path(path)
        table = self.to_arrow()
        with atomic_target(path) as tmp:
            pq.write_table(table, tmp)
        return path

    @classmethod
    def load(cls, path) -> DesignMap:
        """Read a map written by :meth:`save`; ValueError if it is not one (or another format)."""
        _, pq = _pa()
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(path)
        try:
            table = pq.read_table(path)
        except Exception as exc:  # noqa: BLE001 (whatever arrow raises, the file is not a map)
            raise ValueError(f"{path}: not a readable design map ({exc})") from None
        raw = (table.schema.metadata or {}).get(b"hpam")
        if raw is None:
            raise ValueError(f"{path}: not a design map (no hpam metadata)")
        meta = json.loads(raw)
        fv = meta.pop("format_version", None)
        if fv != FORMAT_VERSION:
            raise ValueError(f"{path}: design map format {fv!r}, this hpam reads "
                             f"{FORMAT_VERSION}; rebuild it (hpam map build)")
        missing = [c for c in COLUMNS if c not in table.column_names]
        if missing:
            raise ValueError(f"{path}: design map lacks columns {missing}")
        cols = {}
        for c in COLUMNS:
            v = table.column(c).to_pylist()
            cols[c] = np.array(v, dtype=object) if c in _STR else np.asarray(
                v, dtype=bool if c in _BOOL else np.int64 if c in _INT else float)
        return cls(columns=cols, meta=meta)

    def info(self) -> str:
        m = self.meta
        ok = self.columns["ok"]
        spec = m.get("spec", {})
        lines = [
            f"{self.n_designs} designs, {len(self)} rows ({int((~ok).sum())} failed)",
            f"pressures {spec.get('p_kpa')} kPa, contractions {spec.get('eps')}",
            f"solver {spec.get('method')} {spec.get('options')}",
            (f"hpam {m.get('package_version')}, spec key {m.get('spec_key')}, engine "
            f"{m.get('engine')} x {m.get('workers')}, {m.get('evaluated')} evaluated, "
            f"{m.get('cached')} from cache, {m.get('seconds', float('nan')):.2f} s, created "
            f"{m.get('created')}"),
        ]
        return "\n".join(lines)


def provenance(spec: MapSpec, **extra) -> dict:
    from .. import __version__

    return {"package_version": __version__, "spec": spec.to_dict(), "spec_key": spec.key(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **extra}


__all__ = [
    "COLUMNS",
    "FORMAT_VERSION",
    "DesignCache",
    "DesignMap",
    "provenance",
    "rows_to_columns",
]
