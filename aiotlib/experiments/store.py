"""Tidy result tables under ``data/``, keyed by the resolved config and the code version.

Layout of one experiment's results::

    data/<figure>/<key>/meta.json          resolved config, code version, what the key hashes
    data/<figure>/<key>/parts/<part>.csv   one finished unit of work (written atomically)
    data/<figure>/<key>/results.csv        all parts, concatenated once every part is done
    data/committed/<figure>/<key>/         a long profile's meta.json and results.csv.gz, kept in git

A sweep that is killed loses at most the part it was computing: on the next run the finished
parts are read back and only the missing ones are computed. Every write goes through a temporary
file and an atomic rename, so no reader ever sees half a file.

Committed results (:func:`commit_results`, :func:`find_committed`) let a reviewer replot a profile
that takes hours without its sweep; when the code or the config has changed since, the committed
folder no longer matches the key and :func:`stale_reasons` says what differs.
"""

from __future__ import annotations

import gzip
import io
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm  # text bars: tqdm.auto wants ipywidgets in notebooks (not in the lock) and warns

from aiotlib.config import code_version, config_hash
from aiotlib.model.deployment import atomic_write_bytes, atomic_write_text


@dataclass(frozen=True)
class ResultStore:
    """Where the results of one (figure, resolved config, code version) live."""

    root: Path
    figure: str
    key_material: dict[str, Any]

    @property
    def key(self) -> str:
        return config_hash(self.key_material)

    @property
    def folder(self) -> Path:
        return self.root / self.figure / f"{self.key_material.get('profile', {}).get('name', 'custom')}-{self.key}"

    @property
    def results_path(self) -> Path:
        return self.folder / "results.csv"

    def part_path(self, part_id: str) -> Path:
        return self.folder / "parts" / f"{part_id}.csv"

    def has_results(self) -> bool:
        return self.results_path.exists()

    def load(self) -> pd.DataFrame:
        return pd.read_csv(self.results_path)

    def meta_text(self) -> str:
        """``meta.json``: the figure, the key and what it hashes (resolved config, code version)."""
        meta = {"figure": self.figure, "key": self.key, **self.key_material}
        return json.dumps(meta, indent=1, sort_keys=True, default=str) + "\n"

    def write_meta(self) -> None:
        atomic_write_text(self.folder / "meta.json", self.meta_text())


def store_for(data_dir: Path, figure: str, resolved: dict[str, Any]) -> ResultStore:
    """The store of ``figure`` for a resolved config section; the code version is part of the key."""
    return ResultStore(root=data_dir, figure=figure, key_material={**resolved, "code_version": code_version()})


def _frame_to_csv(frame: pd.DataFrame) -> str:
    buf = io.StringIO()
    frame.to_csv(buf, index=False, float_format="%.17g")
    return buf.getvalue()


def compute_parts(
    store: ResultStore,
    part_ids: Sequence[str],
    compute_part: Callable[[str], pd.DataFrame],
    *,
    desc: str = "",
    progress: bool = True,
    only: Sequence[str] | None = None,
    assemble: bool = True,
) -> pd.DataFrame | None:
    """Compute the missing parts (skipping finished ones), then assemble and return the table.

    ``only``: compute just these part ids (one shard of a multirun; other processes may be
    writing the others). ``assemble=False``: stop after computing, return None.
    """
    if store.has_results():
        return store.load() if assemble else None
    store.write_meta()
    mine = list(part_ids) if only is None else [p for p in part_ids if p in set(only)]
    todo = [p for p in mine if not store.part_path(p).exists()]
    bar = tqdm(total=len(mine), initial=len(mine) - len(todo), desc=desc or store.figure,
               unit="part", disable=not progress, dynamic_ncols=True)
    for part_id in todo:
        frame = compute_part(part_id)
        atomic_write_text(store.part_path(part_id), _frame_to_csv(frame))
        bar.update(1)
    bar.close()
    if not assemble:
        return None
    frames = [pd.read_csv(store.part_path(p)) for p in part_ids]
    table = pd.concat(frames, ignore_index=True)
    atomic_write_text(store.results_path, _frame_to_csv(table))
    return pd.read_csv(store.results_path)


# ----------------------------------------------------------------------------------------------
# Committed results (a long profile's tables kept in git, so a reviewer replots without the sweep)
# ----------------------------------------------------------------------------------------------

#: Compressed table of a committed folder (``meta.json`` beside it).
COMMITTED_TABLE = "results.csv.gz"
STALE_OPTIONS = ("compute", "plot")


@dataclass(frozen=True)
class CommittedResults:
    """One committed folder ``<committed_dir>/<figure>/<profile>-<key>/``: ``meta.json`` and the table."""

    folder: Path
    meta: dict[str, Any]

    def load(self) -> pd.DataFrame:
        return pd.read_csv(self.folder / COMMITTED_TABLE)


def commit_results(store: ResultStore, committed_dir: Path) -> Path:
    """Copy a finished store's table (gzip, byte-for-byte reproducible) and its ``meta.json`` into
    ``committed_dir/<figure>/<folder name>/``; returns that folder."""
    if not store.has_results():
        raise FileNotFoundError(f"{store.results_path} does not exist: compute the figure first")
    folder = committed_dir / store.figure / store.folder.name
    folder.mkdir(parents=True, exist_ok=True)
    data = gzip.compress(store.results_path.read_bytes(), compresslevel=9, mtime=0)
    atomic_write_bytes(folder / COMMITTED_TABLE, data)
    atomic_write_text(folder / "meta.json", store.meta_text())
    return folder


def find_committed(committed_dir: Path, store: ResultStore) -> tuple[CommittedResults | None, list[CommittedResults]]:
    """The committed folder for exactly this store (or None), and the other committed folders of the same
    figure and profile (stale for the current code or config), in name order."""
    base = committed_dir / store.figure
    if not base.is_dir():
        return None, []
    profile = store.folder.name.rsplit("-", 1)[0]
    exact, stale = None, []
    for folder in sorted(base.iterdir()):
        if not (folder / COMMITTED_TABLE).is_file() or folder.name.rsplit("-", 1)[0] != profile:
            continue
        found = CommittedResults(folder, json.loads((folder / "meta.json").read_text()))
        if folder.name == store.folder.name:
            exact = found
        else:
            stale.append(found)
    return exact, stale


def stale_reasons(meta: dict[str, Any], key_material: dict[str, Any]) -> list[str]:
    """Dotted names of what differs between a committed ``meta.json`` and the current key material
    (one level into each section: ``code_version``, ``profile.mc_runs``, ``methods.lp``, ...)."""
    current = json.loads(json.dumps(key_material, default=str))
    out = []
    for key in sorted(set(current) | (set(meta) - {"figure", "key"})):
        a, b = meta.get(key), current.get(key)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out.extend(f"{key}.{k}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k))
        else:
            out.append(key)
    return out

