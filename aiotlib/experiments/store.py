"""Tidy result tables under ``data/``, keyed by the resolved config and the code version.

Layout of one experiment's results::

    data/<figure>/<key>/meta.json          resolved config, code version, what the key hashes
    data/<figure>/<key>/parts/<part>.csv   one finished unit of work (written atomically)
    data/<figure>/<key>/results.csv        all parts, concatenated once every part is done

A sweep that is killed loses at most the part it was computing: on the next run the finished
parts are read back and only the missing ones are computed. Every write goes through a temporary
file and an atomic rename, so no reader ever sees half a file.
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm.auto import tqdm

from aiotlib.config import code_version, config_hash
from aiotlib.model.deployment import atomic_write_text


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

    def write_meta(self) -> None:
        meta = {"figure": self.figure, "key": self.key, **self.key_material}
        atomic_write_text(self.folder / "meta.json", json.dumps(meta, indent=1, sort_keys=True, default=str) + "\n")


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
