/* figure.h — the pieces of `roughgas figure` (figure.c: the figure table and the driver;
 * figure_rows.c: the four figures; figure_data.c: their data files; figure_gnuplot.c: their
 * gnuplot scripts). */
#ifndef RG_CLIENT_FIGURE_H
#define RG_CLIENT_FIGURE_H

#include <jansson.h>
#include <stdio.h>

#include "client.h"

/* One simulated kind: its label, its point style, and what was submitted for it (0: nothing). */
typedef struct {
    const char *kind, *label;
    int pt;
    long long fig1_job, fig4_job, sweep, inset_sweep;
} sim_kind;

typedef struct {
    const char *dir, *format;
    int width, height;
    rg_conn *conn; /* NULL: theory only */
    long long particles;
    int replicas;
    double collisions;
    int nkinds;
    sim_kind kinds[2];
    int missing; /* simulation jobs that did not succeed (their points are left out) */
    int nr_left_out; /* Fig. 2's rows whose N_r is 0 or NaN: a log axis cannot show them, so
                      * the figure says how many */
    int grid;              /* figure map: grid x grid points of (alpha, beta) */
    long long map_sweep;   /* figure map: its theory sweep on the daemon (0: none) */
} fig_opts;

/* One figure: a row of the figure table (figure.c). */
typedef struct {
    const char *which;   /* "1": how `roughgas figure` names it */
    const char *name;    /* "fig1": the stem of its image, script and data files */
    const char *summary; /* what it shows */
    /* What it runs on the daemon for one simulated kind (submitted before anything is waited
     * for), into k's ids; an exit status. */
    int (*submit)(fig_opts *o, sim_kind *k);
    /* Writes its data files: the theory's lines (run here) and the simulated points (waited
     * for, from the daemon). An exit status (error printed). */
    int (*data)(fig_opts *o);
    /* Writes its gnuplot script after the terminal lines. */
    void (*script)(FILE *gp, const fig_opts *o);
    int not_in_all; /* 1: drawn only when named, not by `figure all` (the paper's figures) */
} fig_row;

/* The rows' functions (figure_rows.c). */
int fig1_submit(fig_opts *o, sim_kind *k);
int fig1_data(fig_opts *o);
void fig1_script(FILE *gp, const fig_opts *o);
int fig2_submit(fig_opts *o, sim_kind *k);
int fig2_data(fig_opts *o);
void fig2_script(FILE *gp, const fig_opts *o);
int fig3_submit(fig_opts *o, sim_kind *k);
int fig3_data(fig_opts *o);
void fig3_script(FILE *gp, const fig_opts *o);
int fig4_submit(fig_opts *o, sim_kind *k);
int fig4_data(fig_opts *o);
void fig4_script(FILE *gp, const fig_opts *o);
/* The (alpha, beta) maps (figure_map.c). */
int map_submit(fig_opts *o, sim_kind *k);
int map_data(fig_opts *o);
void map_script(FILE *gp, const fig_opts *o);

/* ---- the daemon (figure.c) */
/* POSTs a simulation job at (alpha, beta), or a sweep over alphas x betas, at the figure's
 * sizes; *id is the new (or cached) job's or sweep's id. An exit status. */
int fig_submit_job(const fig_opts *o, const sim_kind *k, double alpha, double beta,
                   long long *id);
int fig_submit_sweep(const fig_opts *o, const sim_kind *k, const double *alphas, int na,
                     const double *betas, int nb, long long *id);
/* Waits for a job or sweep ("jobs", "sweeps"); *out is its final state (the caller decrefs). */
int fig_await(const fig_opts *o, const char *what, long long id, json_t **out);
/* GET path (a format of the id) as JSON into *out. */
int fig_fetch(const fig_opts *o, json_t **out, const char *fmt, long long id);
/* A job that did not succeed: said on stderr; the figure is drawn without its points. */
void fig_job_missing(fig_opts *o, const sim_kind *k, long long id, const json_t *job);

/* ---- data files (figure_data.c) */
/* A theory job's document, or NULL (error printed). */
json_t *fig_theory(double alpha, double beta, double collisions, int samples);
/* o[a][b] as a number, NaN when it is none. */
double fig_get(const json_t *o, const char *a, const char *b);
/* dir/name opened for writing (NULL: error printed). */
FILE *fig_open_in(const char *dir, const char *name);
/* fig_open_in(o->dir, name). */
FILE *fig_open(const fig_opts *o, const char *name);
/* " x" in the fewest digits that read back as the stored double, or " NaN" (gnuplot leaves it
 * out). */
void fig_num(FILE *f, const json_t *v);
/* "prefix_kind.dat" */
void fig_sim_file(char *buf, size_t size, const char *prefix, const sim_kind *k);
/* The parameters of a stored job, for a data file's header. */
void fig_params_comment(FILE *d, const json_t *params);
/* What a figure needs of one job: waits for it, fetches path (a format of the job id) into
 * *data and opens fig's .dat file into *d. RG_EXIT_OK with *d NULL: the job did not succeed
 * (said, and the figure goes on without it); another status: nothing is open or held. */
int fig_job_data(fig_opts *o, const sim_kind *k, long long id, const char *path,
                 const char *fig, json_t **job, json_t **data, FILE **d);
/* The rows of a finished sweep into the file name, with blocks: one block per alpha (two blank
 * lines between blocks; the sweep runs alpha-major), else one block. row() writes one
 * succeeded point's columns; a point that did not succeed is a comment. */
typedef int (*fig_row_fn)(fig_opts *o, FILE *d, const json_t *pt);
int fig_sweep_data(fig_opts *o, const sim_kind *k, long long sid, const char *name,
                   const char *title, const char *columns, int blocks, fig_row_fn row);

/* ---- gnuplot scripts (figure_gnuplot.c) */
/* Opens dir/name.gp with its terminal lines written (NULL: error printed). */
FILE *fig_script(const fig_opts *o, const char *name);
/* Runs gnuplot on dir/name.gp in dir and prints the image's path. An exit status. */
int fig_render(const fig_opts *o, const char *name);
/* ", 'prefix_kind.dat' SPEC with WITH lc LC pt P ps 0.7 notitle" for every simulated kind. */
void fig_sim_plot(FILE *gp, const fig_opts *o, const char *prefix, const char *spec,
                  const char *with, int lc);
/* One key entry per simulated kind (the symbols' meaning, in black). */
void fig_sim_key(FILE *gp, const fig_opts *o);
/* The figure's title line: what it shows, what the lines and the symbols are, with the
 * simulation sizes. layout NULL: free placement (an inset placed by hand). */
void fig_title_line(FILE *gp, const fig_opts *o, const char *layout, const char *what);

#endif
