"""Store the golden device runs' outputs (run once, from the code the golden files freeze).

    python tests/golden/store_device_golden.py

For every ``tests/golden/device_<name>.toml``: runs it and stores, beside it,
``device_<name>_metrics.csv`` (every row, every column), ``device_<name>_state.npz`` (each
rule's conductances and network time after each task, and the final weights) and
``device_<name>_pulses.sha256`` (a digest of the whole pulse schedule); for the runs named in
:data:`REPLAYED` also the schedule itself, ``device_<name>_pulses.parquet``, so that its
replay is checked against the stored conductances.  ``test_exp_golden.py`` reruns them and
compares to the last bit.  Rerun this only where the physics is meant to change.
"""

from __future__ import annotations

import hashlib
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

GOLDEN = Path(__file__).resolve().parent
sys.path.insert(0, str(GOLDEN.parents[1]))

#: Runs whose pulse schedule is stored whole (small enough to keep in the repository).
REPLAYED = ("variable", "spin")


def pulses_digest(table: pd.DataFrame) -> str:
    """SHA-256 of a pulse table's values, column by column (independent of the dtypes that
    hold them and of the Parquet encoding)."""
    h = hashlib.sha256()
    for name in table.columns:
        col = table[name]
        if not pd.api.types.is_numeric_dtype(col.dtype):
            data = "\n".join(map(str, col.astype(str))).encode()
        elif pd.api.types.is_float_dtype(col.dtype):
            data = np.ascontiguousarray(col.to_numpy(np.float64)).tobytes()
        else:
            data = np.ascontiguousarray(col.to_numpy(np.int64)).tobytes()
        h.update(name.encode() + b"\0" + data)
    return h.hexdigest()


def state_arrays(out: Path) -> dict[str, np.ndarray]:
    """Every conductance snapshot (``g_S`` and ``time_s``) and weight matrix of a run folder."""
    arrays = {}
    for path in sorted(out.glob("conductances_*.npz")):
        z = np.load(path)
        arrays[path.stem + "_g_S"] = z["g_S"]
        arrays[path.stem + "_time_s"] = z["time_s"]
    for path in sorted(out.glob("weights_*.npy")):
        arrays[path.stem] = np.load(path)
    return arrays


def main() -> None:
    from xbar.experiments.config import load_config
    from xbar.experiments.sequential import run_experiment

    for cfg_path in sorted(GOLDEN.glob("device_*.toml")):
        name = cfg_path.stem
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            run_experiment(load_config(cfg_path), out, progress=False)
            shutil.copy(out / "metrics.csv", GOLDEN / f"{name}_metrics.csv")
            np.savez_compressed(GOLDEN / f"{name}_state.npz", **state_arrays(out))
            table = pd.read_parquet(out / "pulses.parquet")
            (GOLDEN / f"{name}_pulses.sha256").write_text(pulses_digest(table) + "\n")
            if name.removeprefix("device_") in REPLAYED:
                shutil.copy(out / "pulses.parquet", GOLDEN / f"{name}_pulses.parquet")
        print(f"stored {name}: {len(table)} pulse trains")


if __name__ == "__main__":
    main()
