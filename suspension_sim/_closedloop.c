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
} cl_sim;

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
                            5 ctrl past command_limit */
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
      if (L->stopped_at[i] < 0) {
        memcpy(S->ctrl, ctrl, sizeof(double) * nc);
        for (int s = 0; s < L->nsub; s++) L->step(S->m, S->d);
      }
      memcpy(L->rec_force + ((size_t)k * n + i) * nu, S->force, sizeof(double) * nu);
      memcpy(L->rec_length + ((size_t)k * n + i) * nu, S->length, sizeof(double) * nu);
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
