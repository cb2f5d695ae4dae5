/* Intel MKL's PARDISO behind the pardiso-project.org API that IPOPT's run-time loader expects
 * (IPOPT option linear_solver=pardiso, pardisolib=<this library>).  An experiment of
 * bench/pardiso_mkl.py, not part of gaitopt.
 *
 * IPOPT calls pardisoinit(pt, mtype, solver, iparm, dparm, error) and
 * pardiso(pt, ..., error, dparm) in the project's signatures and sets the project's iparm
 * values; MKL's functions take no dparm and read some iparm entries differently.  Each call
 * is forwarded with an MKL iparm built from IPOPT's (ordering, refinement steps, pivot
 * perturbation, scaling and matching on or off), MKL's 1x1 + 2x2 Bunch-Kaufman pivoting, and
 * any "k=v,k=v" overrides from GAITOPT_MKL_IPARM; the outputs IPOPT reads (perturbed pivots,
 * inertia, refinement steps, memory) are copied back.  MKL is loaded from GAITOPT_MKL_RT
 * (a path to libmkl_rt.so.*), sequential.  gaitopt_pardiso_stats() reports the number of
 * calls and seconds per phase (11 analysis, 22 factorisation, 33 solve).
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void (*init_fn)(void *, const int *, int *);
typedef void (*pardiso_fn)(void *, const int *, const int *, const int *, const int *, const int *,
                           const void *, const int *, const int *, int *, const int *, int *,
                           const int *, void *, void *, int *);
static init_fn mkl_init;
static pardiso_fn mkl_pardiso;
static int calls[34];
static double seconds[34];

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int load(void) {
  if (mkl_pardiso) return 0;
  const char *path = getenv("GAITOPT_MKL_RT");
  void *h = dlopen(path ? path : "libmkl_rt.so.3", RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    fprintf(stderr, "pardiso_mkl: %s\n", dlerror());
    return -1;
  }
  int (*layer)(int) = (int (*)(int))dlsym(h, "MKL_Set_Threading_Layer");
  if (layer) layer(1); /* MKL_THREADING_SEQUENTIAL */
  mkl_init = (init_fn)dlsym(h, "pardisoinit");
  mkl_pardiso = (pardiso_fn)dlsym(h, "pardiso");
  return mkl_init && mkl_pardiso ? 0 : -1;
}

/* IPOPT checks for these two symbols (a pardiso-project library of version 4 or later, and
 * one that reads OMP_NUM_THREADS) */
void pardiso_ipopt_newinterface(void) {}
void pardiso_exist_parallel(void) {}

void gaitopt_pardiso_stats(int *n, double *s) {
  for (int i = 0; i < 34; i++) {
    n[i] = calls[i];
    s[i] = seconds[i];
  }
}

static int mkl_iparm[64];

void pardisoinit(void *pt, const int *mtype, const int *solver, int *iparm, double *dparm, int *error) {
  (void)solver; (void)iparm; (void)dparm;
  if (load()) {
    *error = -10;
    return;
  }
  mkl_init(pt, mtype, mkl_iparm);
  *error = 0;
}

void pardiso(void *pt, const int *maxfct, const int *mnum, const int *mtype, const int *phase,
             const int *n, const double *a, const int *ia, const int *ja, int *perm, const int *nrhs,
             int *iparm, const int *msglvl, double *b, double *x, int *error, double *dparm) {
  (void)dparm;
  int *p = mkl_iparm;
  p[0] = 1;
  p[1] = iparm[1];            /* ordering: 0 minimum degree, 2 METIS */
  p[5] = iparm[5];            /* the solution overwrites b */
  p[7] = iparm[7];            /* iterative refinement steps */
  p[9] = iparm[9];            /* pivots perturbed below 10^-p */
  p[10] = iparm[10] ? 1 : 0;  /* scaling */
  p[12] = iparm[12] ? 1 : 0;  /* weighted matching */
  p[20] = 1;                  /* 1x1 and 2x2 Bunch-Kaufman pivots */
  p[23] = p[24] = p[26] = p[27] = p[34] = 0;
  const char *over = getenv("GAITOPT_MKL_IPARM");
  for (const char *c = over; c && *c;) {
    int k, v, used;
    if (sscanf(c, "%d=%d%n", &k, &v, &used) != 2 || k < 0 || k > 63) break;
    p[k] = v;
    c += used;
    if (*c == ',') c++;
  }
  double t0 = now();
  mkl_pardiso(pt, maxfct, mnum, mtype, phase, n, a, ia, ja, perm, nrhs, p, msglvl, b, x, error);
  if (*phase > 0 && *phase < 34) {
    calls[*phase]++;
    seconds[*phase] += now() - t0;
  }
  iparm[6] = p[6];
  iparm[13] = p[13];
  iparm[14] = p[14];
  iparm[15] = p[15];
  iparm[16] = p[16];
  iparm[21] = p[21];
  iparm[22] = p[22];
}
