/* IPOPT's KKT factorisation on two cores: the augmented system is split along the time ring of
 * the transcription into two halves and a small separator (two cut points and the global
 * variables), each half is factorised by its own MUMPS instance in parallel, and the separator's
 * Schur complement (the sum of the two halves' parts) by LAPACK's dense LDL^T:
 *
 *     K = [A0 0 B0; 0 A1 B1; B0' B1' C]   inertia(K) = inertia(A0) + inertia(A1) + inertia(S),
 *     S = C - B0' A0^-1 B0 - B1' A1^-1 B1   (Haynsworth),
 *
 * so IPOPT still gets the exact inertia it needs.  MUMPS's module state is not thread safe, so the
 * second instance runs in a second copy of libcoinmumps, loaded into its own link namespace
 * (dlmopen).  The wrapper replaces dmumps_c in libipopt's GOT (one slot, process wide); a matrix
 * without a registered partition, or whose entries cross the partition, goes to MUMPS unchanged,
 * and so does any factorisation the split cannot do (a block's error, a singular separator):
 * then IPOPT's own instance factorises the whole matrix.  Built and loaded by kkt_split.py.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <elf.h>
#ifdef __TINYC__
#define __int128_t long long   /* only in link.h's audit structures, which this file does not use */
#endif
#include <link.h>
#include <pthread.h>
#include <sched.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>
#include "dmumps_c.h"

typedef void (*mumps_fn)(DMUMPS_STRUC_C *);
typedef void (*sytrf_fn)(const char *, const int *, double *, const int *, int *, double *, const int *, int *);
typedef void (*sytrs_fn)(const char *, const int *, const int *, const double *, const int *, const int *,
                         double *, const int *, int *);

/* IPOPT's copy of MUMPS, the second half's (its own namespace), and the first half's when it has
 * its own too (the fast BLAS: gaitopt_kkt_split_install) */
static mumps_fn mumps_main, mumps_second, mumps_first_half;
static int fast_blas = 0;   /* both halves' MUMPS copies call the fast BLAS */
static sytrf_fn sytrf;
static sytrs_fn sytrs;

/* ---- the partitions Python registered: KKT dimension -> part (0, 1 or 2 = separator) ---- */
#define MAX_PARTS 8
static struct { int n; int *part; } parts[MAX_PARTS];
static pthread_mutex_t parts_lock = PTHREAD_MUTEX_INITIALIZER;

/* ---- one half: its own MUMPS instance with the separator as Schur variables ---- */
typedef struct {
  mumps_fn f;
  DMUMPS_STRUC_C id;
  int nb;            /* rows: the half's, then the separator's */
  int *glob;         /* local row -> row of K */
  int64_t nzb;
  int *irn, *jcn;
  double *a;
  int64_t *src;      /* entry k <- entry src[k] of K */
  int *list;         /* the separator's local rows (MUMPS's listvar_schur) */
  double *schur;     /* ns x ns, column major (complete) */
  double *rhs, *red;
} Half;

typedef struct Split {
  DMUMPS_STRUC_C *owner;    /* IPOPT's instance this split serves */
  int n, ns, use;           /* use: the current factorisation is the split's (else IPOPT's) */
  int analysed;             /* IPOPT's own instance has analysed this structure (it is done only
                               when IPOPT's instance must factorise: 73 ms of each solve) */
  int64_t nz;
  int *irn, *jcn, *part;    /* the structure and partition it was built for (to reuse it) */
  int *sep;                 /* separator rows of K */
  Half h[2];
  double *S, *work;
  int *ipiv, lwork;
  struct Split *next;
} Split;

static Split *splits;

/* ---- the worker thread: runs tasks on half 1 ----
 * It spins for SPIN_S after each task before it sleeps: within an IPOPT iteration the next
 * task comes within milliseconds, and waking a sleeping thread (an idle virtual CPU) took
 * 0.5-0.7 ms per hand-off on the 2-core VM, 10 % of a factorisation.  The caller waits for the
 * worker spinning too. */
#if defined(__TINYC__) && !defined(__x86_64__)
#error "tcc: x86-64 only (gcc compiles it elsewhere)"
#endif
/* a spinning thread pauses for its first ~0.1 ms (PAUSES turns), then yields its core at every
 * turn: where other threads wait for one (parallel test workers, sweeps with a process per
 * core) they get it */
#define PAUSES 2000
#if defined(__x86_64__) || defined(__i386__)
#define PAUSE() __asm__ volatile("pause" ::: "memory")
#else
#define PAUSE() __asm__ volatile("" ::: "memory")
#endif
#define RELAX(k) do { if ((k) < PAUSES) PAUSE(); else sched_yield(); } while (0)
#ifdef __TINYC__
#define FENCE() __asm__ volatile("mfence" ::: "memory")
#else
#define FENCE() __sync_synchronize()
#endif
#define SPIN_S 0.005
enum { T_NONE, T_ANALYSE, T_FACTOR, T_REDUCE, T_EXPAND, T_END };
static pthread_mutex_t wlock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t wcond = PTHREAD_COND_INITIALIZER;
static volatile int wtask = T_NONE, wsleeping = 0;
static int wstarted = 0;
static Half *volatile whalf;
static pthread_t wthread;

static double seconds(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void run(Half *h, int task) {
  if (task == T_ANALYSE) {
    h->id.job = 1;
  } else if (task == T_FACTOR) {
    h->id.job = 2;
  } else if (task == T_END) {
    h->id.job = -2;
  } else {
    h->id.rhs = h->rhs; h->id.nrhs = 1; h->id.lrhs = h->nb;
    h->id.redrhs = h->red; h->id.lredrhs = h->id.size_schur;
    h->id.icntl[25] = task == T_REDUCE ? 1 : 2;
    h->id.job = 3;
  }
  h->f(&h->id);
  h->id.icntl[25] = 0;
}

static void *worker(void *arg) {
  (void)arg;
  for (;;) {
    double idle = seconds();
    for (long k = 0; wtask == T_NONE; k++) {
      RELAX(k);
      if ((k & 1023) == 1023 && seconds() - idle > SPIN_S) {
        pthread_mutex_lock(&wlock);
        wsleeping = 1;
        while (wtask == T_NONE) pthread_cond_wait(&wcond, &wlock);
        wsleeping = 0;
        pthread_mutex_unlock(&wlock);
      }
    }
    FENCE();
    run(whalf, wtask);
    FENCE();
    wtask = T_NONE;
  }
  return NULL;
}

/* A forked child has no worker (threads do not survive fork): it starts its own on first use. */
static void forked(void) {
  wstarted = 0; wtask = T_NONE; wsleeping = 0;
  pthread_mutex_init(&wlock, NULL);
  pthread_cond_init(&wcond, NULL);
}

static int start_worker(void) {
  if (wstarted) return 1;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED);
  wstarted = pthread_create(&wthread, &attr, worker, NULL) == 0;
  pthread_attr_destroy(&attr);
  return wstarted;
}

/* half 1 on the worker, half 0 here, then wait for the worker (both here without one) */
static void both(Split *s, int task) {
  if (!start_worker()) {
    run(&s->h[0], task);
    run(&s->h[1], task);
    return;
  }
  whalf = &s->h[1];
  FENCE();
  wtask = task;
  FENCE();
  pthread_mutex_lock(&wlock);
  if (wsleeping) pthread_cond_signal(&wcond);
  pthread_mutex_unlock(&wlock);
  run(&s->h[0], task);
  for (long k = 0; wtask != T_NONE; k++) RELAX(k);
  FENCE();
}

static void half_free(Half *h) {
  free(h->glob); free(h->irn); free(h->jcn); free(h->a); free(h->src); free(h->list);
  free(h->schur); free(h->rhs); free(h->red);
}

static void split_free(Split *s, int end_instances) {
  if (end_instances) both(s, T_END);
  half_free(&s->h[0]); half_free(&s->h[1]);
  free(s->sep); free(s->S); free(s->work); free(s->ipiv);
  free(s->irn); free(s->jcn); free(s->part); free(s);
}

/* Build the halves of K (IPOPT's instance, analysed) under partition ``part``; NULL when an entry
 * couples the two halves or a half's analysis fails. */
static Split *split_new(DMUMPS_STRUC_C *id, const int *part) {
  int n = id->n, count[3] = {0, 0, 0};
  int64_t nz = id->nnz ? id->nnz : id->nz;
  for (int i = 0; i < n; i++) {
    if (part[i] < 0 || part[i] > 2) return NULL;
    count[part[i]]++;
  }
  if (!count[0] || !count[1]) return NULL;      /* nothing to split */
  for (int64_t k = 0; k < nz; k++) {
    int p = part[id->irn[k] - 1], q = part[id->jcn[k] - 1];
    if ((p == 0 && q == 1) || (p == 1 && q == 0)) return NULL;
  }
  Split *s = calloc(1, sizeof *s);
  s->owner = id; s->n = n;
  s->sep = malloc(sizeof(int) * n);
  for (int i = 0; i < n; i++) if (part[i] == 2) s->sep[s->ns++] = i;
  int ns = s->ns;
  int *loc = malloc(sizeof(int) * n);
  for (int b = 0; b < 2; b++) {
    Half *h = &s->h[b];
    h->f = b ? mumps_second : (mumps_first_half ? mumps_first_half : mumps_main);
    h->glob = malloc(sizeof(int) * n);
    for (int i = 0; i < n; i++) loc[i] = 0;
    for (int i = 0; i < n; i++) if (part[i] == b) { h->glob[h->nb] = i; loc[i] = ++h->nb; }
    for (int k = 0; k < ns; k++) { h->glob[h->nb] = s->sep[k]; loc[s->sep[k]] = ++h->nb; }
    h->irn = malloc(sizeof(int) * nz); h->jcn = malloc(sizeof(int) * nz);
    h->a = malloc(sizeof(double) * nz); h->src = malloc(sizeof(int64_t) * nz);
    for (int64_t k = 0; k < nz; k++) {
      int r = id->irn[k] - 1, c = id->jcn[k] - 1;
      if (!loc[r] || !loc[c]) continue;
      if (b == 1 && part[r] == 2 && part[c] == 2) continue;   /* the separator's own entries: half 0 */
      h->irn[h->nzb] = loc[r]; h->jcn[h->nzb] = loc[c]; h->src[h->nzb] = k; h->a[h->nzb] = 0.0; h->nzb++;
    }
    int *list = h->list = malloc(sizeof(int) * (ns ? ns : 1));
    for (int k = 0; k < ns; k++) list[k] = loc[s->sep[k]];
    h->schur = malloc(sizeof(double) * (size_t)(ns ? ns : 1) * (ns ? ns : 1));
    h->rhs = malloc(sizeof(double) * h->nb); h->red = malloc(sizeof(double) * (ns ? ns : 1));
    memset(&h->id, 0, sizeof h->id);
    h->id.job = -1; h->id.par = 1; h->id.sym = id->sym; h->id.comm_fortran = -987654;
    h->f(&h->id);
    memcpy(h->id.icntl, id->icntl, sizeof id->icntl);
    memcpy(h->id.cntl, id->cntl, sizeof id->cntl);
    h->id.icntl[0] = -1; h->id.icntl[1] = -1; h->id.icntl[2] = -1; h->id.icntl[3] = 0;
    h->id.n = h->nb; h->id.nnz = h->nzb; h->id.irn = h->irn; h->id.jcn = h->jcn; h->id.a = h->a;
    h->id.size_schur = ns; h->id.listvar_schur = list; h->id.icntl[18] = 3;   /* centralised, complete */
    h->id.schur = h->schur; h->id.schur_lld = ns;
    h->id.nprow = 1; h->id.npcol = 1; h->id.mblock = 100; h->id.nblock = 100;
  }
  free(loc);
  both(s, T_ANALYSE);                          /* the two analyses in parallel */
  if (s->h[0].id.infog[0] < 0 || s->h[1].id.infog[0] < 0) {
    both(s, T_END);
    half_free(&s->h[0]); half_free(&s->h[1]);
    free(s->sep); free(s);
    return NULL;
  }
  s->S = malloc(sizeof(double) * (size_t)(ns ? ns : 1) * (ns ? ns : 1));
  s->ipiv = malloc(sizeof(int) * (ns ? ns : 1));
  s->lwork = 64 * (ns ? ns : 1);
  s->work = malloc(sizeof(double) * s->lwork);
  s->nz = nz;
  s->irn = malloc(sizeof(int) * nz); memcpy(s->irn, id->irn, sizeof(int) * nz);
  s->jcn = malloc(sizeof(int) * nz); memcpy(s->jcn, id->jcn, sizeof(int) * nz);
  s->part = malloc(sizeof(int) * n); memcpy(s->part, part, sizeof(int) * n);
  return s;
}

/* Factorise K by halves; 0 on success (inertia in *neg), -1 when IPOPT's instance must do it. */
static int split_factor(Split *s, const DMUMPS_STRUC_C *id, int *neg) {
  for (int b = 0; b < 2; b++) {
    Half *h = &s->h[b];
    for (int64_t k = 0; k < h->nzb; k++) h->a[k] = id->a[h->src[k]];
    h->id.cntl[0] = id->cntl[0];               /* IPOPT raises the pivot tolerance at times */
  }
  both(s, T_FACTOR);
  for (int b = 0; b < 2; b++) {
    /* MUMPS's workspace too small (-8, -9): twice the margin, as IPOPT does, at most 4 times */
    Half *h = &s->h[b];
    for (int k = 0; k < 4 && (h->id.infog[0] == -8 || h->id.infog[0] == -9); k++) {
      h->id.icntl[13] *= 2;
      run(h, T_FACTOR);
    }
  }
  if (s->h[0].id.infog[0] < 0 || s->h[1].id.infog[0] < 0) return -1;
  int ns = s->ns, count = s->h[0].id.infog[11] + s->h[1].id.infog[11];
  if (ns) {
    for (size_t k = 0; k < (size_t)ns * ns; k++) s->S[k] = s->h[0].schur[k] + s->h[1].schur[k];
    int info = 0;
    sytrf("L", &ns, s->S, &ns, s->ipiv, s->work, &s->lwork, &info);
    if (info != 0) return -1;
    for (int k = 0; k < ns; k++) {
      double d11 = s->S[(size_t)k * ns + k];
      if (s->ipiv[k] > 0) { count += d11 < 0; continue; }
      double d21 = s->S[(size_t)k * ns + k + 1], d22 = s->S[(size_t)(k + 1) * ns + k + 1];
      double det = d11 * d22 - d21 * d21;      /* a 2x2 block: one of each sign when det < 0 */
      count += det < 0 ? 1 : (d11 < 0 ? 2 : 0);
      k++;
    }
  }
  *neg = count;
  return 0;
}

static void split_solve(Split *s, double *rhs) {
  int ns = s->ns, one = 1, info = 0;
  for (int b = 0; b < 2; b++) {
    Half *h = &s->h[b];
    int nown = h->nb - ns;
    for (int l = 0; l < nown; l++) h->rhs[l] = rhs[h->glob[l]];
    for (int l = nown; l < h->nb; l++) h->rhs[l] = b == 0 ? rhs[h->glob[l]] : 0.0;
  }
  both(s, T_REDUCE);
  if (ns) {
    double *y = s->h[0].red;
    for (int k = 0; k < ns; k++) y[k] += s->h[1].red[k];
    sytrs("L", &ns, &one, s->S, &ns, s->ipiv, y, &ns, &info);
    memcpy(s->h[1].red, y, sizeof(double) * ns);
  }
  both(s, T_EXPAND);
  for (int b = 0; b < 2; b++) {
    Half *h = &s->h[b];
    for (int l = 0; l < h->nb - ns; l++) rhs[h->glob[l]] = h->rhs[l];
  }
  for (int k = 0; k < ns; k++) rhs[s->sep[k]] = s->h[0].red[k];
}

static Split *find(DMUMPS_STRUC_C *id) {
  for (Split *s = splits; s; s = s->next) if (s->owner == id) return s;
  return NULL;
}

static void drop(DMUMPS_STRUC_C *id) {
  for (Split **p = &splits; *p; p = &(*p)->next)
    if ((*p)->owner == id) { Split *s = *p; *p = s->next; split_free(s, 1); return; }
}

/* the split of ``id`` was built for this structure (and partition: a new solve of the same NLP) */
static int same_structure(const Split *s, const DMUMPS_STRUC_C *id) {
  int64_t nz = id->nnz ? id->nnz : id->nz;
  return s->n == id->n && s->nz == nz && !memcmp(s->irn, id->irn, sizeof(int) * nz)
         && !memcmp(s->jcn, id->jcn, sizeof(int) * nz);
}

static int same(const Split *s, const DMUMPS_STRUC_C *id, const int *part) {
  return part && same_structure(s, id) && !memcmp(s->part, part, sizeof(int) * id->n);
}

static pthread_mutex_t split_lock = PTHREAD_MUTEX_INITIALIZER;   /* one split at work at a time */

static int factorisations, split_factorisations, split_solves;
static int fail_next;       /* tests: the next this many split factorisations fail (IPOPT's instance does them) */

static void dispatch(DMUMPS_STRUC_C *id) {
  int job = id->job;
  if (job == -2) { drop(id); mumps_main(id); return; }
  if (job == 1) {
    /* the analysis: the halves' now, IPOPT's own instance's when it first has to factorise */
    pthread_mutex_lock(&parts_lock);
    const int *part = NULL;
    for (int i = 0; i < MAX_PARTS; i++) if (parts[i].n == id->n && parts[i].part) part = parts[i].part;
    Split *old = find(id), *s = NULL;
    if (old && same(old, id, part)) {
      s = old;
    } else {
      int analysed = old && old->analysed && same_structure(old, id);
      drop(id);
      s = part ? split_new(id, part) : NULL;
      if (s) { s->analysed = analysed; s->next = splits; splits = s; }
    }
    pthread_mutex_unlock(&parts_lock);
    if (s) {
      s->use = 0;
      id->info[0] = 0; id->infog[0] = 0;
      return;
    }
    mumps_main(id);
    return;
  }
  Split *s = find(id);
  if (job == 2) {
    factorisations++;
    int neg;
    /* IPOPT's search for dependent rows (ICNTL(24)) needs MUMPS's own null-pivot list */
    int forced = fail_next > 0 && s && fail_next--;
    if (s && !forced && id->icntl[23] == 0 && split_factor(s, id, &neg) == 0) {
      s->use = 1;
      split_factorisations++;
      id->info[0] = 0; id->infog[0] = 0; id->infog[11] = neg;
      return;
    }
    if (s) {
      s->use = 0;
      if (!s->analysed) {
        id->job = 1;
        mumps_main(id);
        id->job = 2;
        if (id->info[0] < 0) return;     /* IPOPT reports the analysis's error as the factorisation's */
        s->analysed = 1;
      }
    }
    mumps_main(id);
    return;
  }
  if (job == 3 && s && s->use) {
    split_solve(s, id->rhs);
    split_solves++;
    id->info[0] = 0; id->infog[0] = 0;
    return;
  }
  mumps_main(id);
}

void gaitopt_dmumps_c(DMUMPS_STRUC_C *id) {
  pthread_mutex_lock(&split_lock);
  dispatch(id);
  pthread_mutex_unlock(&split_lock);
}

/* ---- GOT patching: libipopt's slot for dmumps_c -> gaitopt_dmumps_c ---- */
struct got { const char *lib, *sym; void *fn; int done; };

static int patch_one(struct dl_phdr_info *info, size_t size, void *data) {
  (void)size;
  struct got *g = data;
  if (!info->dlpi_name || !strstr(info->dlpi_name, g->lib)) return 0;
  ElfW(Dyn) *dyn = NULL;
  for (int i = 0; i < info->dlpi_phnum; i++)
    if (info->dlpi_phdr[i].p_type == PT_DYNAMIC) dyn = (ElfW(Dyn) *)(info->dlpi_addr + info->dlpi_phdr[i].p_vaddr);
  if (!dyn) return 0;
  ElfW(Sym) *symtab = NULL; char *strtab = NULL; ElfW(Rela) *tabs[2] = {NULL, NULL}; size_t sizes[2] = {0, 0};
  for (ElfW(Dyn) *d = dyn; d->d_tag != DT_NULL; d++) {
    if (d->d_tag == DT_SYMTAB) symtab = (ElfW(Sym) *)d->d_un.d_ptr;
    else if (d->d_tag == DT_STRTAB) strtab = (char *)d->d_un.d_ptr;
    else if (d->d_tag == DT_JMPREL) tabs[0] = (ElfW(Rela) *)d->d_un.d_ptr;
    else if (d->d_tag == DT_PLTRELSZ) sizes[0] = d->d_un.d_val;
    else if (d->d_tag == DT_RELA) tabs[1] = (ElfW(Rela) *)d->d_un.d_ptr;
    else if (d->d_tag == DT_RELASZ) sizes[1] = d->d_un.d_val;
  }
  if (!symtab || !strtab) return 0;
  long page = sysconf(_SC_PAGESIZE);
  for (int t = 0; t < 2; t++) {
    if (!tabs[t]) continue;
    for (size_t i = 0; i < sizes[t] / sizeof(ElfW(Rela)); i++) {
      ElfW(Rela) *r = &tabs[t][i];
      size_t si = ELF64_R_SYM(r->r_info);
      if (!si || strcmp(strtab + symtab[si].st_name, g->sym)) continue;
      void **slot = (void **)(info->dlpi_addr + r->r_offset);
      uintptr_t p = (uintptr_t)slot & ~(uintptr_t)(page - 1);
      if (mprotect((void *)p, (size_t)page, PROT_READ | PROT_WRITE)) continue;
      *slot = g->fn;
      g->done++;
    }
  }
  return 0;
}

/* Load the second MUMPS copy, start the worker and patch libipopt.  ``mumps``: the path of
 * libcoinmumps (IPOPT's copy, already loaded).  Returns the number of slots patched (1), or a
 * negative number: -1 IPOPT's MUMPS not loaded, -2 no second namespace, -3 no LAPACK, -4 no
 * worker thread, 0 no slot found. */
static mumps_fn load_copy(const char *path, int fast) {
  void *h = dlmopen(LM_ID_NEWLM, path, RTLD_NOW | RTLD_LOCAL);
  if (!h) return NULL;
  if (fast) {          /* one BLAS thread per copy: each half has its own core */
    void (*threads)(int) = (void (*)(int))dlsym(h, "openblas_set_num_threads");
    if (threads) threads(1);
  }
  return (mumps_fn)dlsym(h, "dmumps_c");
}

/* ``blas_mumps``: NULL, or a library whose dependencies are a fast BLAS and then libcoinmumps
 * (kkt_split.py's shim): each half then runs in its own copy of MUMPS whose BLAS calls go to it
 * (the first library of a new link namespace heads its symbol lookup); if either copy does not
 * load, the second half's copy is the plain one and the first half IPOPT's own. */
int gaitopt_kkt_split_install(const char *mumps, const char *blas_mumps) {
  if (mumps_main) return 1;
  void *h = dlopen(mumps, RTLD_NOW | RTLD_NOLOAD);
  if (!h) return -1;
  mumps_fn first = (mumps_fn)dlsym(h, "dmumps_c");
  sytrf = (sytrf_fn)dlsym(h, "dsytrf_");
  sytrs = (sytrs_fn)dlsym(h, "dsytrs_");
  if (!first) return -1;
  if (!sytrf || !sytrs) return -3;
  if (blas_mumps && *blas_mumps) {
    mumps_first_half = load_copy(blas_mumps, 1);
    mumps_second = mumps_first_half ? load_copy(blas_mumps, 1) : NULL;
    fast_blas = mumps_second != NULL;
    if (!fast_blas) mumps_first_half = NULL;
  }
  if (!mumps_second) mumps_second = load_copy(mumps, 0);
  if (!mumps_second) return -2;
  if (!start_worker()) return -4;
  pthread_atfork(NULL, NULL, forked);
  mumps_main = first;
  struct got g = {"libipopt.so", "dmumps_c", (void *)gaitopt_dmumps_c, 0};
  dl_iterate_phdr(patch_one, &g);
  if (!g.done) mumps_main = NULL;
  return g.done;
}

/* 1 when both halves use the fast BLAS. */
int gaitopt_kkt_split_fast_blas(void) { return fast_blas; }

/* The partition of KKT systems of dimension n (part[i] in {0, 1, 2}; all 2: factorised whole). */
int gaitopt_kkt_split_register(int n, const int *part) {
  if (n <= 0) return -1;
  pthread_mutex_lock(&parts_lock);
  int slot = -1;
  for (int i = 0; i < MAX_PARTS; i++) if (parts[i].n == n) slot = i;
  for (int i = 0; i < MAX_PARTS && slot < 0; i++) if (!parts[i].part) slot = i;
  if (slot < 0) slot = 0;
  free(parts[slot].part);
  parts[slot].part = malloc(sizeof(int) * n);
  memcpy(parts[slot].part, part, sizeof(int) * n);
  parts[slot].n = n;
  pthread_mutex_unlock(&parts_lock);
  return slot;
}

/* tests: make the next ``k`` factorisations that would be split fall back to IPOPT's instance */
void gaitopt_kkt_split_fail_next(int k) {
  pthread_mutex_lock(&split_lock);
  fail_next = k;
  pthread_mutex_unlock(&split_lock);
}

/* Tests: split, factorise and solve the symmetric matrix given by its triplets (1-based, each
 * entry once, either triangle) under ``part``, with IPOPT's default MUMPS settings.  Returns 0
 * (inertia in *neg, the solution in rhs), -1 when not installed, -2 when the matrix does not
 * split under ``part``, -3 when the split cannot factorise it. */
int gaitopt_kkt_split_selftest(int n, int64_t nz, int *irn, int *jcn, double *a, const int *part,
                               double *rhs, int *neg) {
  if (!mumps_main) return -1;
  DMUMPS_STRUC_C *id = calloc(1, sizeof *id);
  id->job = -1; id->par = 1; id->sym = 2; id->comm_fortran = -987654;
  mumps_main(id);
  id->icntl[0] = -1; id->icntl[1] = -1; id->icntl[2] = -1; id->icntl[3] = 0;
  id->n = n; id->nnz = nz; id->irn = irn; id->jcn = jcn; id->a = a;
  pthread_mutex_lock(&split_lock);
  Split *s = split_new(id, part);
  int r = -2;
  if (s) {
    r = split_factor(s, id, neg) == 0 ? 0 : -3;
    if (r == 0) split_solve(s, rhs);
    split_free(s, 1);
  }
  pthread_mutex_unlock(&split_lock);
  id->job = -2;
  mumps_main(id);
  free(id);
  return r;
}

/* factorisations seen, done by halves, solves done by halves */
void gaitopt_kkt_split_counts(int *out) {
  out[0] = factorisations; out[1] = split_factorisations; out[2] = split_solves;
}
