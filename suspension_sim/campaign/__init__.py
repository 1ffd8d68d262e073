"""Robustness campaigns: many controllers, parameter points, roads, faults and physics switches.

A campaign file (TOML, every key checked; paths relative to the file)::

    description = "free text"
    scenario = "../scenarios/full_bump_50.toml"   # the base: model, physics, actuator, road,
                                                  # controller timing ([controller] start/delay/noise)
    # ... or the scenario's own tables inline: [model], [physics], [actuator], [road], [timing],
    # [controller] (start, delay, noise), [[fault]]; with a base scenario they override its keys
    # ([physics] is below: its scalars override the base's, its lists are sweeps)
    controllers = ["../controllers/thesis_full_h2gc_50.json",   # artifacts (.json)
                   "../controllers/thesis_half_hinfgc_20.toml", # or design specs (.toml): synthesized once
                   "my_gain.npz",                               # controllers designed elsewhere (.npz, .mat,
                                                                # the .json `suspension-sim import` writes)
                   {kind = "callable", target = "my_module:factory", inputs = ["x1", "x2"], unit = "N",
                    sign = 1}]                                  # or a [controller] table: lti, callable, skyhook
    baselines = true          # add "passive" and the model's LQR artifact (controllers/<model>_lqr.json)
    seed = 0                  # interior samples
    worst_logs = 0            # MCAP logs of each controller's N worst runs, in DIR/worst/ (see below)
    worst_by = "peak_body_acceleration"   # what "worst" ranks by: one of WORST_METRICS
    [points]
    nominal = true
    vertices = true           # every vertex of the polytope
    interior = 8              # uniform samples inside it (seeded)
    scale = [1.5, 2.0]        # the vertices of the polytope enlarged about nominal by these factors
    uncertainty = {M_s = 0.2} # the polytope; default the base scenario's [model.uncertainty], else
                              # the first artifact's design polytope
    [points.beyond]           # one parameter at a time, the others nominal: factors on the nominal value
    M_s = [0.3, 2.0, 3.0]
    [roads]                   # road keys; a list is a sweep dimension, a scalar overrides the base road
    amplitude = [0.01, 0.05]
    speed_kmh = [40.0, 70.0]
    [faults]                  # every combination of these is one fault case (plus none if no table)
    actuator = ["all", "de"]  # "all": every actuator derated together
    efficiency = [1.0, 0.5, 0.0]
    time = [0.0]
    static = false            # true: the static force is lost too
    include_none = false      # true: also the case without a fault
    [physics]                 # nonlinearity switches; a list is a sweep dimension
    unilateral_tyre = [true, false]
    travel_limits = [true]
    tyre = ["point", "ring"]  # the tyre tier (suspension_sim.tyres)
    rolling = [false, true]   # ring: the car rolls over still roads (a "rolling" results column)

Every value is checked as the file is read: counts are integers with upper bounds (``interior`` and
every sweep's length at most 1e6, ``worst_logs`` at most :data:`~.parse.MAX_WORST_LOGS`, the whole
campaign at most :data:`~.parse.MAX_SIMULATIONS` simulations), factors and fault levels finite and in
range (``scale`` and ``beyond`` factors in (0, 1e6], efficiencies in [0, 1], times in [0, 1e6] s), every
point's parameters within their physical range.  The size of one batch (its records and MuJoCo steps
over all points) is estimated before a point is drawn, against :mod:`suspension_sim.budget`'s limit
(``suspension-sim --max-values N``).  A controller designed elsewhere (``lti``, ``callable``) is built on
the nominal model when the file is read, so a wrong signal name is an error before anything runs.

Every combination of (controller, road, fault, physics) is one **batch**:
one :func:`~suspension_sim.runner.run_batch` call over all parameter points
(one MuJoCo ``Batch``, per-simulation models through ``set_models``).

Results: ``DIR/results.csv``, one row per simulation (see :data:`COLUMNS`
for the fixed columns; then ``param_<name>`` for every swept parameter and
``road_<key>`` for every swept road key).  Rows are appended batch by batch,
each with its ``job`` key (a hash of everything that defines the
simulation), so an interrupted campaign rerun skips the finished batches.
An append is all or nothing (a full disk cuts it back to the rows before
it, a torn last line is never read); the summaries, plots and
``report.html`` are written atomically (:mod:`suspension_sim.files`).
Local workers ignore SIGINT: Ctrl-C is handled by the parent alone (one
line, exit 130) and terminates the pool.

The LMI bound against the measured cost: for an artifact designed with the
step change of variables (``disturbance = "step"``) on a step road whose
amplitudes are ``a`` times the design step, ``measured_cost = sqrt(int z'z
dt) / a`` with ``z = C (x - E w) + D u`` from the plant's performance output
at that point's parameters, the artifact's weights and the strut's actual
dynamic force ``u``; that is the vertex's H2 norm in the linear limit and
``bound_held = measured_cost <= bound``.  Otherwise (road-disturbance designs,
output-feedback costs on initial conditions, non-step roads) only
``cost_energy = int z'z dt`` is reported and ``bound_held`` is empty,
except for a road-disturbance design (white road velocity) on a cleat or
pothole road: there ``measured_cost = sqrt(int z'z dt) / sum_k |w_{k+1} -
w_k|``, the held road's jumps being impulses of road velocity (norm over
the wheels), each of whose responses has energy at most ``|jump|^2
||G||_2^2``, so that ``measured_cost <= bound`` in the linear regime (the
triangle inequality over the jumps: a loose bound; the rows give how
close each run comes).
Baselines without a certificate (passive) have no bound.

``distance`` is a point's largest relative deviation from nominal,
``max_i |v_i / nominal_i - 1|``; the summaries give, per controller, the
smallest distance at which a run diverged.

The passive baseline and faults: a fault scales the strut's *dynamic*
command, and with ``static = true`` its static force too (see
:mod:`suspension_sim.actuator`).  The passive suspension has no command,
and its springs carry the weight (its static force is 0), so no fault case
can change its run.  It therefore runs each fault case it cannot feel once,
as the fault-free case: its rows have an empty ``fault_actuator`` (and
``fault_efficiency = 1``), one per point, road and physics case, instead of
one per fault case.  A fault case is kept for it only if it removes a
non-zero static force (:func:`static_force_lost`), which no shipped
passive model has; the campaign's notes say how many cases were folded.

Worst-run logs (``worst_logs = N`` or ``suspension-sim campaign --worst N``):
after the campaign, each controller's N worst runs (over all its points,
roads, fault and physics cases) are re-simulated, in this process, and
logged, one MCAP file each, ``DIR/worst/<controller>_<job>.mcap``, with
``DIR/worst/index.csv`` listing the current selection by rank.  **Worst**
(:func:`worst_rows`): runs that diverged or were stopped (``stable``
false) first, then the largest ``worst_by`` (default the peak body
acceleration, which every run has, and which bump-stop impacts, tyre
lift-off and actuator saturation all show up in); a run without a value
of ``worst_by`` (``measured_cost`` of the passive or a non-step design)
ranks after those with one, and ties (and those) go by peak body
acceleration, then results order.  Each run is expressed as a scenario
(the campaign's base with the point's values as ``[model.parameters]``
and no polytope, the variant's road, faults and physics, the controller's
artifact) and run through the ``suspension-sim run`` path
(:func:`~suspension_sim.scenario.build_run`, ``run_batch``,
:func:`~suspension_sim.log.write_run`), so the log carries that scenario
(as JSON) and the artifact, opens with ``suspension-sim inspect`` and is
re-simulated bit for bit by ``suspension-sim replay``.  Its one simulation
is labelled ``nominal`` (the scenario's only point); the log's scenario
description names the campaign point, controller and job.  The re-run is
checked against its results row: ``stable``, ``status`` and ``bound_held``
exactly, every metric, ``iso_wk_rms``, ``measured_cost`` and
``cost_energy`` within ``REPRODUCE_RTOL`` relative (``index.csv`` gives the
largest relative difference; the CLI exits 1 if a run is not reproduced).
The tolerance because the campaign ran the simulation in a batch of all
its points: the loop forms the state feedback as matrix products over
every simulation's row, which round differently from a batch of one (in
the last bits: up to 6e-15 relative seen, on the quarter car's LQR
batches of 44).  A campaign with
measurement noise cannot be re-run one simulation at a time (the runner
draws the noise for the whole batch), so ``worst_logs`` with
``[controller] noise`` is an error.  Finished logs are kept on a rerun
(their logged metrics are checked against the row); a torn one is
written again.

The package, by stage: :mod:`.parse` (the file, expanded into controllers,
points and variants), :mod:`.jobs` (one frozen :class:`~.jobs.Job` per
batch, and the rows it gives), :mod:`.results` (the results file and
resume), :mod:`.execute` (here, a local pool or Dask), :mod:`.worst`
(worst-run logs), :mod:`.summary` and :mod:`.plots`.
"""
from __future__ import annotations

from .execute import Outcome, execute, progress_bar, run_campaign, run_dask, run_pool
from .jobs import COLUMNS, METRIC_FIELDS, Job, compiled_model, job_rows, jobs, make_job, run_job
from .parse import (PHYSICS_SWITCHES, WORST_METRICS, Campaign, ControllerEntry, FaultCase, Point, Variant,
                    check_worst, load_campaign, parse_campaign, scenario_data, static_force_lost)
from .plots import PLOT_METRICS, make_plots
from .results import ResultsFile, header, read_results
from .summary import SUMMARY_METRICS, format_summary, summarize
from .worst import (EXACT_FIELDS, INDEX_COLUMNS, REPRODUCE_ATOL, REPRODUCE_RTOL, REPRODUCED_FIELDS, point_scenario,
                    rerun, row_difference, worst_rows, write_worst_logs)

__all__ = [
    "COLUMNS", "Campaign", "ControllerEntry", "FaultCase", "Job", "METRIC_FIELDS", "Outcome",
    "PHYSICS_SWITCHES", "PLOT_METRICS", "Point", "ResultsFile", "SUMMARY_METRICS", "Variant",
    "WORST_METRICS", "check_worst", "compiled_model", "execute", "format_summary", "header", "job_rows",
    "jobs", "load_campaign", "make_job", "make_plots", "parse_campaign", "progress_bar", "read_results",
    "run_campaign", "run_dask", "run_job", "run_pool", "scenario_data", "static_force_lost", "summarize",
    "EXACT_FIELDS", "INDEX_COLUMNS", "REPRODUCE_ATOL", "REPRODUCE_RTOL", "REPRODUCED_FIELDS", "point_scenario",
    "rerun", "row_difference", "worst_rows", "write_worst_logs",
]
