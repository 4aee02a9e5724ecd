"""Parameter sweeps: many flights, resumable, on the local cores or a Dask cluster.

A sweep is a list of cases, each a full set of run parameters (:data:`PARAMETERS`, defaults:
the paper's flexible wing, Table I kinematics, Table II models). It is described by a dict (a
TOML or JSON file for ``flapwing sweep SPEC``)::

    {"base": {"model": "dbet", "mass_mg": 40},            # fixed values (optional)
     "grid": {"f1_hz": {"start": 30, "stop": 100, "step": 0.1},   # cartesian product
              "mass_mg": [40, 60, 80]},
     "cases": [{"f1_hz": 55, "pitch_amplitude_deg": 30}]}  # extra single cases (optional)

**Modal analysis once per wing.** Cases that share the planform, thickness, modulus, density and
Poisson's ratio share one finite-element solve, cached on disk by those inputs. ``f1_hz`` and
``mass_mg`` then scale that model exactly (:meth:`modal.ModalModel.scaled`: frequencies with
stiffness, mass-normalised shapes and a_k, b_k with mass), so the paper's 2 103-case study needs
one modal analysis.

**Nothing lost.** The output folder holds ``sweep.json`` (the canonical case list, so a folder of
another sweep is refused), one record per finished case in ``cases/<id>.json``, written
atomically (temporary file + rename) by the process that ran it, as soon as it finishes, and
the table ``results.csv`` (one row per case). Re-running with the same folder skips every case
with a valid record and redoes missing, partial or corrupt ones. A case that fails (a diverging
wing, say) is recorded with its error and the others go on.

**Safe to stop, kill or start twice.** Ctrl-C or SIGTERM stops a sweep within seconds
(:class:`SweepInterrupted`; the command exits with status 130): queued cases are cancelled,
running workers terminated, every finished record kept, and ``results.csv`` written with the
unfinished cases as rows of status ``pending`` (so the table always has one row per case). If the
sweep's process is killed outright, its workers notice and exit within a second. A second sweep
started on a folder while one runs there is refused at once (an OS lock on ``sweep.lock``, freed
when the process holding it dies, however it dies: :class:`SweepBusy`). Repeated cases run once.
A record that is damaged or not of its case (non-finite outputs, other inputs, unknown status) is
computed again, with a warning naming it, and so is a damaged cached modal model. A spec of more
than :data:`MAX_CASES` cases is refused from its grid sizes before anything is built (about 1 kB
per case in memory and in ``sweep.json``; ``max_cases`` / ``--max-cases`` raises the limit).

**Parallel.** Cases run in chunks on a process pool of the local cores (``workers``), or on a
Dask distributed cluster (``scheduler``: an address, or ``"local"`` for a LocalCluster); the
results are identical, each case being computed by the same code from the same inputs.

Modules, each importing only those before it: :mod:`.cases` (the case schema and a case's solver
inputs), :mod:`.store` (the sweep folder: manifest, records, modal cache, table),
:mod:`.executors` (running cases: in this process, a process pool or Dask), :mod:`.driver`
(:func:`run_sweep`).
"""

from .cases import MAX_CASES, OUTPUTS, PARAMETERS, STRUCTURAL, case_id, expand, flight_inputs, load_spec, \
    modal_model_for, paper_study, scaled_model
from .driver import SweepInterrupted, SweepSummary, run_sweep
from .executors import run_case, run_chunk
from .store import FORMAT, SweepBusy, read_record, write_record, write_table

__all__ = ["FORMAT", "MAX_CASES", "OUTPUTS", "PARAMETERS", "STRUCTURAL", "SweepBusy", "SweepInterrupted",
           "SweepSummary", "case_id", "expand", "flight_inputs", "load_spec", "modal_model_for", "paper_study",
           "read_record", "run_case", "run_chunk", "run_sweep", "scaled_model", "write_record", "write_table"]
