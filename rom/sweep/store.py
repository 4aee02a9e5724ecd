"""The result store of a sweep folder: its manifest (``sweep.json``), one record per case
(``cases/<id>.json``, written atomically), the modal-model cache (``modal/``) and the table
(``results.csv``)."""

from __future__ import annotations

import csv
import hashlib
import json
import os
from pathlib import Path

from .cases import OUTPUTS, PARAMETERS, _structural_key, case_id, modal_model_for

FORMAT = "flapwing-sweep"


def _prepare_folder(folder: Path, cases: list[dict]) -> None:
    ids = [case_id(c) for c in cases]
    manifest = {"format": FORMAT, "cases": len(cases), "ids_sha1": hashlib.sha1("".join(ids).encode()).hexdigest()}
    path = folder / "sweep.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            raise ValueError(f"{path} exists but is not a sweep manifest; use another output folder") from None
        if old.get("format") != FORMAT or old.get("ids_sha1") != manifest["ids_sha1"]:
            raise ValueError(f"output folder {folder} holds a different sweep ({old.get('cases')} cases); "
                             "use another folder or remove it")
    elif folder.exists() and any(folder.iterdir()):
        raise ValueError(f"output folder {folder} is not empty and holds no sweep; use another folder")
    (folder / "cases").mkdir(parents=True, exist_ok=True)
    (folder / "modal").mkdir(exist_ok=True)
    if not path.exists():
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({**manifest, "inputs": cases}))
        os.replace(tmp, path)


def write_record(folder: Path, record: dict) -> None:
    """Atomically write one case record (temporary file, then rename)."""
    path = folder / "cases" / f"{record['id']}.json"
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(record))
    os.replace(tmp, path)


def read_record(path: Path, expected_id: str) -> dict | None:
    """A finished record, or None when it is missing, partial or corrupt."""
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") != FORMAT or record.get("id") != expected_id \
            or record.get("status") not in ("ok", "failed"):
        return None
    if record["status"] == "ok" and not all(isinstance(record.get(k), (int, float)) for k in OUTPUTS[:4]):
        return None
    return record


def _base_models(folder: Path, cases: list[dict]) -> dict:
    """One modal model per wing, from the folder's cache or a fresh FE solve."""
    from flapwing import modal

    models = {}
    n_modes = max(c["retain"] for c in cases)
    for key in sorted({_structural_key(c) for c in cases}):
        case = next(c for c in cases if _structural_key(c) == key)
        path = folder / "modal" / f"{key}_{n_modes}.npz"
        model = modal.load(path) if path.exists() else None
        if model is None:
            model = modal_model_for(case, n_modes)
            model.save(path)
        model.info["sweep_key"] = f"{key}_{n_modes}"
        models[key] = model
    return models


def write_table(folder: Path, records: list[dict]) -> Path:
    """``results.csv``: one row per case (inputs, outputs, status, error); pandas.read_csv reads it."""
    path = folder / "results.csv"
    names = list(PARAMETERS)
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case_id", *names, *OUTPUTS, "status", "error", "seconds"])
        for r in records:
            inputs = r["inputs"]
            w.writerow([r["id"], *("" if inputs[n] is None else inputs[n] for n in names),
                        *(r.get(k, "") for k in OUTPUTS), r["status"], r["error"], f"{r['seconds']:.6f}"])
    os.replace(tmp, path)
    return path
