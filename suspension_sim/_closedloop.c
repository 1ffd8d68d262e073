/* The runner's folded static law, closed around mj_step in C.
 *
 * One control sample of simulation i is, exactly as runner._fast_loop does it
 * with numpy:
 *
 *     raw  = [qpos; qvel; act]                       (recorded)
 *     check raw every check_every samples            (non-finite, runaway, reset)
 *     ctrl = raw F[k] + c[k, i]                      (recorded, written to MjData)
 *     check ctrl                                     (non-finite, past command_limit)
 *     nsub x mj_step                                 (unless the simulation stopped)
 *     actuator_force, actuator_length                (recorded)
 *
 * On a contact tyre tier (a cl_road) the road moves as tyres.RoadDrive moves it on mujoco.batch.Batch:
 * a contact road is put at the sample's height and held, the bench's plate ramps within the step; the
 * ring's window of road is copied into the simulation's heightfields and its strips' mocap bodies are
 * put where they are (before each physics step under a still car, once a step under a rolling one).
 * After the physics steps mj_forward makes the sensors current; they are recorded and the ring's depth
 * guarded.  What needs Python (a rolling car off its track, a ring that may have sunk
 * too deep) ends the simulation's call at that sample with an event for the caller (cl_road.event).
 *
 * The code needs no MuJoCo header: every MjData array it touches comes as a
 * pointer the caller took from mujoco.MjData's own arrays, and mj_step and
 * mj_getState (for the clock) as function pointers, so it cannot disagree
 * with the installed MuJoCo's struct layout.  It is called through ctypes, which releases the GIL, so Python
 * threads run disjoint simulations in parallel.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stddef.h>
#include <string.h>

typedef void (*cl_step_fn)(const void* m, void* d);
typedef void (*cl_get_state_fn)(const void* m, const void* d, double* state, int sig);

/* a contact tier's road in one simulation: its mocap positions, sensors and (ring) heightfields */
typedef struct {
  double* mocap_pos;
  const double* sensordata;
  float* const* cells;          /* (ncorner): each corner's heightfield data (nrows x width floats) */
  const float* const* profile;  /* (ncorner): each corner's road in its heightfield's units (ncolumns floats) */
} cl_sim_road;

/* one simulation: its model and data, and the MjData arrays the loop uses */
typedef struct {
  const void* m;
  void* d;
  const double* qpos;
  const double* qvel;
  const double* act;
  double* ctrl;
  const double* force;
  const double* length;
  const cl_sim_road* road;  /* a contact tier's, or NULL */
} cl_sim;

/* a contact tier's road, shared by every simulation (tyres.RoadDrive) */
typedef struct {
  cl_step_fn forward;       /* mj_forward: the sensors at the end of each control step */
  int ncorner, vertical, ramp, rolling, windowed, nrows, width, nsensor;
  int stride, pad;          /* rolling: tyres.RollingLattice's points per control step, and its padding */
  int surge_q, surge_v;     /* rolling: the car's x and speed */
  double h, half, start, speed, deepest;
  const int* mocap;         /* (ncorner) mocap ids of the strips */
  const int* at_tread;      /* (ncorner) sensordata addresses: tread compression, wheel height */
  const int* at_length;
  const int* window;        /* (N) first column of control step k's window, for a car on its track */
  const double* columns;    /* road positions of the profile's columns */
  const double* heights;    /* (N + 1, ncorner) road heights at the control samples (vertical) */
  const double* x0;         /* (nsim, ncorner) strips' x: base - start (rolling), base (still) */
  const double* z;          /* (nsim, ncorner) strips' z: base + floor; vertical: the roads' base */
  const double* fraction;   /* (nsub) (s + 0.5) / nsub: the still car's road mid-step */
  const double* rest;       /* (N, ncorner) rigid rings' height at the end of step k (rolling: the highest
                               near its track, a bound) */
  double* rec_sensors;      /* (N, nsim, nsensor) */
  int* event;               /* (nsim) 0 none, 1 guard the ring (Python), 2 off track: a window from Python */
  int* resume;              /* (nsim) the sample to go on from after an event */
  int* laid;                /* (nsim) the window in the heightfields, -1 none */
  const int* override_k;    /* (nsim) a window Python found for sample override_k ... */
  const int* override_j0;   /* (nsim) ... its first column */
  double* sunk;             /* (nsim) how deep the ring of a stopped simulation sank (m) */
} cl_road;

/* the loop, shared by every simulation; arrays are C-contiguous */
typedef struct {
  cl_step_fn step;       /* mj_step */
  cl_get_state_fn get_state; /* mj_getState, for the clock */
  int time_sig;          /* mjSTATE_TIME */
  int N;                 /* control samples; states are recorded at 0..N */
  int nsub;              /* physics steps per control step */
  int nsim, nq, nv, na, nctrl, nact, nx;
  int check_every;
  double dt, runaway, command_limit;
  const double* F;       /* (N, ns, nctrl), ns = nq + nv + na */
  const double* c;       /* (N, nsim, nctrl) */
  const double* s_offset; /* (ns): raw = s + s_offset */
  const double* T;       /* (nsim, nx, ns): plant state x = T s */
  double* rec_s;         /* (N + 1, nsim, ns) raw states */
  double* rec_ctrl;      /* (N, nsim, nctrl) */
  double* rec_force;     /* (N, nsim, nact) */
  double* rec_length;    /* (N, nsim, nact) */
  int* stopped_at;       /* (nsim) sample of the stop, -1 while running */
  int* reason;           /* (nsim) 1 non-finite, 2 runaway, 3 reset by MuJoCo, 4 non-finite ctrl,
                            5 ctrl past command_limit, 6 a ring sank too deep (ring tier) */
  const cl_road* road;   /* a contact tier's road, or NULL (the point tyre) */
} cl_loop;

/* runner._check for one simulation: 0 if it may go on */
static int cl_check(const cl_loop* L, const cl_sim* S, int i, const double* raw, int k) {
  int ns = L->nq + L->nv + L->na;
  for (int j = 0; j < ns; j++) {
    if (!isfinite(raw[j])) return 1;
  }
  const double* T = L->T + (size_t)i * L->nx * ns;
  for (int r = 0; r < L->nx; r++) {
    double x = 0.0;
    for (int j = 0; j < ns; j++) x += T[(size_t)r * ns + j] * (raw[j] - L->s_offset[j]);
    if (!(fabs(x) <= L->runaway)) return 2;
  }
  /* MuJoCo restarts the clock when it resets a simulation; half a physics step of slack absorbs the
     clock's own rounding, which passes 1e-9 s within a minute of simulated time */
  double t;
  L->get_state(S->m, S->d, &t, L->time_sig);
  if (fabs(t - k * L->dt) > 0.5 * L->dt / L->nsub) return 3;
  return 0;
}

/* runner._check_ctrl for one simulation: 0 if its ctrl may be applied */
static int cl_check_ctrl(const cl_loop* L, const double* ctrl) {
  int huge = 0;
  for (int l = 0; l < L->nctrl; l++) {
    if (!isfinite(ctrl[l])) return 4;
    if (!(fabs(ctrl[l]) <= L->command_limit)) huge = 1;
  }
  return huge ? 5 : 0;
}

/* The ring's window for control step k of simulation i (its first column), laid into its heightfields;
   -1: the car is off its track and Python has not found its window yet (event 2). */
static int cl_ring_window(const cl_loop* L, const cl_sim* S, int i, int k, int* off_track) {
  const cl_road* R = L->road;
  int j0 = R->window[k];
  *off_track = 0;
  if (R->rolling) {   /* tyres.RollingLattice.on_track */
    double x = S->qpos[R->surge_q], v = S->qvel[R->surge_v];
    int on = x >= (double)(k * R->stride - R->pad + 2) * R->h &&
             x + v * L->dt <= (double)((k + 1) * R->stride + R->pad - 2) * R->h;
    if (!on) {
      if (R->override_k[i] != k) return -1;
      j0 = R->override_j0[i];
      *off_track = 1;
    }
  }
  if (R->laid[i] != j0) {   /* the road moves a cell every few control steps */
    const cl_sim_road* D = S->road;
    for (int j = 0; j < R->ncorner; j++) {
      for (int r = 0; r < R->nrows; r++) {
        memcpy(D->cells[j] + (size_t)r * R->width, D->profile[j] + j0, sizeof(float) * R->width);
      }
    }
    R->laid[i] = j0;
  }
  return j0;
}

/* the strips' x at road position p (still car) or standing (rolling, p unused), shifted by the window */
static void cl_ring_place(const cl_road* R, const cl_sim* S, int i, double p, double shift) {
  double* mocap = S->road->mocap_pos;
  for (int j = 0; j < R->ncorner; j++) {
    double x = R->rolling ? R->x0[(size_t)i * R->ncorner + j] : R->x0[(size_t)i * R->ncorner + j] - p;
    if (R->windowed) x = x + shift;
    mocap[3 * R->mocap[j]] = x;
    mocap[3 * R->mocap[j] + 2] = R->z[(size_t)i * R->ncorner + j];
  }
}

/* a vertical road at fraction f of control step k (held at sample k's height unless it ramps) */
static void cl_lift(const cl_road* R, const cl_sim* S, int i, int k, double f) {
  const double* h0 = R->heights + (size_t)k * R->ncorner;
  const double* h1 = h0 + R->ncorner;
  double* mocap = S->road->mocap_pos;
  for (int j = 0; j < R->ncorner; j++) {
    double w = R->ramp ? h0[j] + f * (h1[j] - h0[j]) : h0[j];
    mocap[3 * R->mocap[j] + 2] = R->z[(size_t)i * R->ncorner + j] + w;
  }
}

/* control step k of a living simulation on a contact tier: 0, or the event that ends its call */
static int cl_road_step(const cl_loop* L, const cl_sim* S, int i, int k, int* off_track) {
  const cl_road* R = L->road;
  double shift = 0.0;
  if (R->vertical) {   /* the contact tiers' roads, the bench's plate: only their height moves */
    if (!R->ramp) cl_lift(R, S, i, k, 0.0);
    for (int s = 0; s < L->nsub; s++) {
      if (R->ramp) cl_lift(R, S, i, k, R->fraction[s]);
      L->step(S->m, S->d);
    }
    if (R->ramp) cl_lift(R, S, i, k, 1.0);
    R->forward(S->m, S->d);
    return 0;
  }
  if (R->windowed) {
    int j0 = cl_ring_window(L, S, i, k, off_track);
    if (j0 < 0) return 2;
    shift = R->columns[j0] + R->half;
  }
  if (R->rolling) {
    cl_ring_place(R, S, i, 0.0, shift);
    for (int s = 0; s < L->nsub; s++) L->step(S->m, S->d);
  } else {   /* the road under a still car moves every physics step: where it is mid-step */
    for (int s = 0; s < L->nsub; s++) {
      cl_ring_place(R, S, i, R->start + R->speed * ((double)k + R->fraction[s]) * L->dt, shift);
      L->step(S->m, S->d);
    }
    cl_ring_place(R, S, i, R->start + R->speed * ((double)k + 1.0) * L->dt, shift);
  }
  R->forward(S->m, S->d);
  return 0;
}

/* tyres.RoadDrive.guard for one simulation after control step k: 0, 1 (Python guards it) or 6 (sank) */
static int cl_ring_guard(const cl_loop* L, const cl_sim* S, int i, int k, int off_track) {
  const cl_road* R = L->road;
  if (!R->windowed) return 0;
  if (off_track) return 1;
  double most = -INFINITY;   /* the deepest corner's sink (NaN if any is: then no stop, as numpy's max) */
  for (int j = 0; j < R->ncorner; j++) {
    double bottom = S->road->sensordata[R->at_length[j]] + S->road->sensordata[R->at_tread[j]];
    double sunk = R->rest[(size_t)k * R->ncorner + j] - bottom;
    if (sunk > most || isnan(sunk)) most = sunk;
  }
  if (!(most > R->deepest)) return 0;
  if (R->rolling) return 1;   /* that was a bound: Python reads the car's own */
  R->sunk[i] = most;
  return 6;
}

/* Run simulations [i0, i1) over control samples [k0, k1), k1 <= N + 1. */
int cl_run(const cl_loop* L, const cl_sim* sims, int i0, int i1, int k0, int k1) {
  int nq = L->nq, nv = L->nv, na = L->na, ns = nq + nv + na;
  int nc = L->nctrl, nu = L->nact, n = L->nsim;
  for (int i = i0; i < i1; i++) {
    const cl_sim* S = sims + i;
    for (int k = k0; k < k1; k++) {
      double* raw = L->rec_s + ((size_t)k * n + i) * ns;
      memcpy(raw, S->qpos, sizeof(double) * nq);
      memcpy(raw + nq, S->qvel, sizeof(double) * nv);
      memcpy(raw + nq + nv, S->act, sizeof(double) * na);
      if (L->stopped_at[i] < 0 && (k % L->check_every == 0 || k == L->N)) {
        int why = cl_check(L, S, i, raw, k);
        if (why) {
          L->stopped_at[i] = k;
          L->reason[i] = why;
        }
      }
      if (k == L->N) break;
      double* ctrl = L->rec_ctrl + ((size_t)k * n + i) * nc;
      const double* Fk = L->F + (size_t)k * ns * nc;
      const double* ck = L->c + ((size_t)k * n + i) * nc;
      for (int l = 0; l < nc; l++) {
        double acc = 0.0;
        for (int j = 0; j < ns; j++) acc += raw[j] * Fk[(size_t)j * nc + l];
        ctrl[l] = acc + ck[l];
      }
      if (L->stopped_at[i] < 0) {
        int why = cl_check_ctrl(L, ctrl);
        if (why) {
          L->stopped_at[i] = k;
          L->reason[i] = why;
        }
      }
      int alive = L->stopped_at[i] < 0, off_track = 0, why = 0;
      if (alive) memcpy(S->ctrl, ctrl, sizeof(double) * nc);
      if (alive && L->road == NULL) {
        for (int s = 0; s < L->nsub; s++) L->step(S->m, S->d);
      } else if (alive && cl_road_step(L, S, i, k, &off_track)) {
        L->road->event[i] = 2;    /* Python finds the window and calls again from k */
        L->road->resume[i] = k;
        break;
      }
      memcpy(L->rec_force + ((size_t)k * n + i) * nu, S->force, sizeof(double) * nu);
      memcpy(L->rec_length + ((size_t)k * n + i) * nu, S->length, sizeof(double) * nu);
      if (L->road == NULL) continue;
      const cl_road* R = L->road;
      memcpy(R->rec_sensors + ((size_t)k * n + i) * R->nsensor, S->road->sensordata, sizeof(double) * R->nsensor);
      if (alive) why = cl_ring_guard(L, S, i, k, off_track);
      if (why == 6) {
        L->stopped_at[i] = k + 1;
        L->reason[i] = 6;
      } else if (why == 1) {
        R->event[i] = 1;          /* Python guards step k and calls again from k + 1 */
        R->resume[i] = k + 1;
        break;
      }
    }
  }
  return 0;
}

/* sizes the Python side checks its ctypes mirrors against */
size_t cl_sizeof_loop(void) { return sizeof(cl_loop); }
size_t cl_sizeof_sim(void) { return sizeof(cl_sim); }

/* an importable module, so that the package finds this library like any extension */
static struct PyModuleDef closedloop_module = {
    PyModuleDef_HEAD_INIT, "_closedloop",
    "The runner's static-law loop in C; called through ctypes (see suspension_sim.compiled).",
    -1, NULL,
};

PyMODINIT_FUNC PyInit__closedloop(void) { return PyModule_Create(&closedloop_module); }
