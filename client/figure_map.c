/* figure_map.c — `roughgas figure map`: maps over the (alpha, beta) plane of the GS stationary
 * a02 and theta and of the relaxation period N_r (the max over the quantities), with
 * beta_max(alpha), the beta of the largest a02 at each alpha, drawn on each.
 *
 * The grid is --grid N: alpha = 1/N … 1, beta = -0.98 … 1 in N points each. With a daemon it is
 * one theory sweep through the daemon's cache (the stationary values from the sweep, N_r from
 * each point's stored result); without one the theory runs here. Data: map.dat (alpha, beta,
 * a02, theta, N_r, one block per alpha: gnuplot's image scans) and map_betamax.dat. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "figure.h"
#include "job.h"
#include "quantity.h"

/* Grid values rounded to 9 decimals: the last beta is 1, not 1 + 2e-16, and a sweep of the
 * same grid (bench_theory --daemon) meets this one in the cache. */
static double tidy(double x)
{
    return round(x * 1e9) / 1e9;
}

static double grid_alpha(const fig_opts *o, int i)
{
    return tidy((double)(i + 1) / o->grid);
}

static double grid_beta(const fig_opts *o, int j)
{
    return tidy(-0.98 + 1.98 * j / (o->grid - 1));
}

int map_submit(fig_opts *o, sim_kind *k)
{
    if (k != &o->kinds[0]) /* the theory's, once for all kinds */
        return RG_EXIT_OK;
    int n = o->grid;
    double *a = malloc((size_t)n * sizeof *a), *b = malloc((size_t)n * sizeof *b);
    json_t *body = NULL;
    if (a && b) {
        for (int i = 0; i < n; i++)
            a[i] = grid_alpha(o, i), b[i] = grid_beta(o, i);
        body = json_pack("{s:s,s:o,s:o}", "kind", "theory", "alpha", rg_json_array_of(a, n),
                         "beta", rg_json_array_of(b, n));
    }
    free(a);
    free(b);
    if (body == NULL) {
        rg_client_print_error("out_of_memory", "out of memory building the map's sweep", "");
        return RG_EXIT_FAIL;
    }
    json_t *ans = NULL;
    int ex = rg_client_call(o->conn, "POST", "/v1/sweeps", body, &ans);
    if (ex == RG_EXIT_OK && (o->map_sweep = json_integer_value(json_object_get(ans, "id"))) <= 0) {
        rg_client_print_error("bad_response", "the daemon's answer has no id", "id");
        ex = RG_EXIT_FAIL;
    }
    json_decref(ans);
    return ex;
}

/* One point: a02, theta, N_r (NaN: none). */
typedef struct {
    double a02, theta, nr;
} map_point;

/* The points from the daemon's sweep, in its order (alpha-major, as the grid). */
static int points_daemon(fig_opts *o, map_point *pts, long long *first_job)
{
    json_t *sw = NULL;
    int ex = fig_await(o, "sweeps", o->map_sweep, &sw);
    const json_t *points = json_object_get(sw, "points");
    if (ex == RG_EXIT_OK && json_array_size(points) != (size_t)o->grid * (size_t)o->grid) {
        rg_client_print_error("bad_response", "the map's sweep has another number of points", "");
        ex = RG_EXIT_FAIL;
    }
    size_t i;
    json_t *pt;
    json_array_foreach(points, i, pt) {
        if (ex != RG_EXIT_OK)
            break;
        long long job = json_integer_value(json_object_get(pt, "job"));
        if (i == 0)
            *first_job = job;
        pts[i] = (map_point){NAN, NAN, NAN};
        if (!rg_client_in_state(pt, RG_JOB_SUCCEEDED)) {
            fig_job_missing(o, &(sim_kind){"theory", "theory", 0, 0, 0, 0, 0}, job, pt);
            continue;
        }
        pts[i].a02 = fig_get(pt, "stationary", rg_quantity_name(RG_Q_A02));
        pts[i].theta = fig_get(pt, "stationary", rg_quantity_name(RG_Q_THETA));
        json_t *doc = NULL;
        ex = fig_fetch(o, &doc, "/v1/jobs/%lld/result", job);
        pts[i].nr = fig_get(json_object_get(doc, "relaxation"), "N_r", "max");
        json_decref(doc);
    }
    json_decref(sw);
    return ex;
}

/* The points by the theory run here (a short evolution: the maps need none of it). */
static int points_here(const fig_opts *o, map_point *pts)
{
    for (int i = 0; i < o->grid; i++)
        for (int j = 0; j < o->grid; j++) {
            json_t *doc = fig_theory(grid_alpha(o, i), grid_beta(o, j), 10, 2);
            if (doc == NULL)
                return RG_EXIT_FAIL;
            map_point *p = &pts[i * o->grid + j];
            p->a02 = fig_get(doc, "stationary", rg_quantity_name(RG_Q_A02));
            p->theta = fig_get(doc, "stationary", rg_quantity_name(RG_Q_THETA));
            p->nr = fig_get(json_object_get(doc, "relaxation"), "N_r", "max");
            json_decref(doc);
        }
    return RG_EXIT_OK;
}

/* 15 digits, the documents' precision: the same text whether the theory ran here or on the
 * daemon. NaN: none (gnuplot leaves it out). */
static void num(FILE *f, double x)
{
    if (isfinite(x))
        fprintf(f, " %.15g", x);
    else
        fputs(" NaN", f);
}

static int write_files(const fig_opts *o, const map_point *pts, long long first_job)
{
    FILE *d = fig_open(o, "map.dat"), *m = d ? fig_open(o, "map_betamax.dat") : NULL;
    if (m == NULL) {
        if (d)
            fclose(d);
        return RG_EXIT_FAIL;
    }
    if (o->conn)
        fprintf(d, "# GS maps: theory sweep %lld (the stored results, jobs from %lld)\n",
                o->map_sweep, first_job);
    else
        fprintf(d, "# GS maps: the theory run here\n");
    fprintf(d, "# alpha beta a02 theta N_r(max); one block per alpha\n");
    fprintf(m, "# GS beta_max(alpha): the beta of the largest a02 on the grid\n"
               "# alpha beta_max a02_max\n");
    int n = o->grid;
    for (int i = 0; i < n; i++) {
        double best = -INFINITY, bmax = NAN;
        for (int j = 0; j < n; j++) {
            const map_point *p = &pts[i * n + j];
            fprintf(d, "%.6g %.6g", grid_alpha(o, i), grid_beta(o, j));
            num(d, p->a02);
            num(d, p->theta);
            num(d, p->nr);
            fputc('\n', d);
            if (p->a02 > best)
                best = p->a02, bmax = grid_beta(o, j);
        }
        fputc('\n', d);
        /* (at alpha = 1 nothing cools: a02 = 0 everywhere has no maximum) */
        if (isfinite(bmax) && grid_alpha(o, i) < 1.0)
            fprintf(m, "%.6g %.6g %.10g\n", grid_alpha(o, i), bmax, best);
    }
    int bad = ferror(d) || ferror(m);
    bad |= fclose(d) != 0;
    bad |= fclose(m) != 0;
    if (bad)
        rg_client_print_error("io_error", "cannot write map.dat", "out");
    return bad ? RG_EXIT_FAIL : RG_EXIT_OK;
}

int map_data(fig_opts *o)
{
    size_t n = (size_t)o->grid * (size_t)o->grid;
    map_point *pts = malloc(n * sizeof *pts);
    if (pts == NULL) {
        rg_client_print_error("out_of_memory", "out of memory for the map", "grid");
        return RG_EXIT_FAIL;
    }
    long long first = 0;
    int ex = o->conn ? points_daemon(o, pts, &first) : points_here(o, pts);
    if (ex == RG_EXIT_OK)
        ex = write_files(o, pts, first);
    free(pts);
    return ex;
}

void map_script(FILE *gp, const fig_opts *o)
{
    /* Columns of map.dat: alpha 1, beta 2, a02 3, theta 4, N_r 5. The colour boxes stand right
     * of each map, in the spacing between them, and the line is named in the title (no key):
     * nothing covers data. */
    fputs("# GS maps over (alpha, beta): a02, theta, N_r; the line is beta_max(alpha)\n", gp);
    fprintf(gp, "set multiplot layout 1,3 margins 0.05,0.93,0.1,0.86 spacing 0.12,0 title "
                "\"GS theory over the ({/Symbol a}, {/Symbol b}) plane, %d x %d points%s; "
                "black line: {/Symbol b}_{max}({/Symbol a}), the {/Symbol b} of the largest "
                "a_{02}\"\n",
            o->grid, o->grid, o->conn ? " (the daemon's stored results)" : "");
    fputs("set xlabel '{/Symbol a}'\nset ylabel '{/Symbol b}' offset 1.5,0\n"
          "set xrange [0:1]\nset yrange [-1:1]\nunset key\n"
          "set palette rgbformulae 33,13,10\nset colorbox vertical user origin graph 1.04, "
          "graph 0 size graph 0.05, graph 1\nset datafile missing 'NaN'\n",
          gp);
    static const char *const panel[3][3] = {
        {"(a) a_{02}", "3", "unset logscale cb\nset format cb '%g'"},
        {"(b) {/Symbol q}", "4", "set logscale cb\nset format cb '10^{%L}'"},
        {"(c) N_r (max over the quantities)", "5", "set logscale cb\nset format cb '10^{%L}'"},
    };
    for (int k = 0; k < 3; k++)
        fprintf(gp, "set title '%s'\n%s\nplot 'map.dat' using 1:2:%s with image, "
                    "'map_betamax.dat' using 1:2 with lines lw 2 lc 'black'\n",
                panel[k][0], panel[k][2], panel[k][1]);
    fputs("unset multiplot\n", gp);
}
