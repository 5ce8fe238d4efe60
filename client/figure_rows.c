/* figure_rows.c — the four figures of `roughgas figure`, each a row of figure.c's table: what
 * it runs on the daemon, its data files, its gnuplot script.
 *   Fig. 1  θ and the four cumulants vs N at (α, β) = (0.7, −0.575)
 *   Fig. 2  N_r (the maximum over θ and the cumulants) and −1/Re(s) vs β at α = 0.9 and 0.7;
 *           inset: N_r vs α at β = 0
 *   Fig. 3  stationary a20, a11, a00⁽¹⁾ vs β at α = 0.9 (a) and 0.7 (b); a02 (c) with the inset
 *           β_max(α) where the GS a02 peaks; θ (d)
 *   Fig. 4  the marginals φ_c, φ_w at (0.9, −0.75) beside the Maxwellian, log scale for the tail
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "figure.h"
#include "quantity.h"

/* The simulation grid: Fig. 2 and 3 share one sweep per kind (alpha-major: index 0 is
 * α = 0.9); its β = −0.75 at α = 0.9 is also Fig. 4's job, and the inset's sweep shares the
 * main one's (0.9, 0) and (0.7, 0). β stops at −0.8: nearer −1 the relaxation takes ≳ 10³
 * collisions per particle. */
static const double SIM_ALPHAS[] = {0.9, 0.7};
static const double SIM_BETAS[] = {-0.8, -0.75, -0.6, -0.5, -0.25, 0, 0.25, 0.5, 0.75, 1};
static const double SIM_INSET_ALPHAS[] = {0.1, 0.3, 0.5, 0.7, 0.9};
#define NSIM_ALPHAS (int)(sizeof SIM_ALPHAS / sizeof *SIM_ALPHAS)
#define NSIM_BETAS (int)(sizeof SIM_BETAS / sizeof *SIM_BETAS)
#define NSIM_INSET (int)(sizeof SIM_INSET_ALPHAS / sizeof *SIM_INSET_ALPHAS)

/* The sweep Fig. 2 and Fig. 3 share, submitted once per kind. */
static int submit_main_sweep(fig_opts *o, sim_kind *k)
{
    if (k->sweep)
        return RG_EXIT_OK;
    return fig_submit_sweep(o, k, SIM_ALPHAS, NSIM_ALPHAS, SIM_BETAS, NSIM_BETAS, &k->sweep);
}

int fig2_submit(fig_opts *o, sim_kind *k)
{
    static const double beta0 = 0.0;
    int ex = submit_main_sweep(o, k);
    if (ex == RG_EXIT_OK)
        ex = fig_submit_sweep(o, k, SIM_INSET_ALPHAS, NSIM_INSET, &beta0, 1, &k->inset_sweep);
    return ex;
}

int fig3_submit(fig_opts *o, sim_kind *k)
{
    return submit_main_sweep(o, k);
}

int fig4_submit(fig_opts *o, sim_kind *k)
{
    return fig_submit_job(o, k, 0.9, -0.75, &k->fig4_job);
}

/* ---- the simulated points' data files */

/* Fig. 1: the job's curves, one row per grid point (N > 0): N then each quantity and its se. */
static int fig1_sim(fig_opts *o, const sim_kind *k)
{
    json_t *job, *cv;
    FILE *d;
    int ex = fig_job_data(o, k, k->fig1_job, "/v1/jobs/%lld/curves?quantity=theta,a20,a02,a11,a00_1",
                      "fig1", &job, &cv, &d);
    if (d == NULL)
        return ex;
    const json_t *c = json_object_get(cv, "curves") ? json_object_get(cv, "curves") : cv;
    fprintf(d, "# Fig. 1: %s job %lld at alpha = 0.7, beta = -0.575 (the stored curves)\n",
            k->label, k->fig1_job);
    fig_params_comment(d, json_object_get(job, "params"));
    fprintf(d, "# N");
    for (int q = 0; q < RG_NSTATE; q++)
        fprintf(d, " %s %s_se", rg_quantity_name((rg_quantity)q),
                rg_quantity_name((rg_quantity)q));
    fputc('\n', d);
    const json_t *N = json_object_get(c, "N");
    for (size_t i = 0; i < json_array_size(N); i++) {
        if (!(json_number_value(json_array_get(N, i)) > 0))
            continue; /* (N = 0 has no place on a log axis) */
        fig_num(d, json_array_get(N, i));
        for (int q = 0; q < RG_NSTATE; q++) {
            char se[32];
            const char *qn = rg_quantity_name((rg_quantity)q);
            snprintf(se, sizeof se, "%s_se", qn);
            fig_num(d, json_array_get(json_object_get(c, qn), i));
            fig_num(d, json_array_get(json_object_get(c, se), i));
        }
        fputc('\n', d);
    }
    fclose(d);
    json_decref(job);
    json_decref(cv);
    return RG_EXIT_OK;
}

static int row_stationary(fig_opts *o, FILE *d, const json_t *pt)
{
    (void)o;
    fig_num(d, json_object_get(pt, "beta"));
    const json_t *st = json_object_get(pt, "stationary"), *se = json_object_get(pt, "stationary_se");
    for (int q = 0; q < RG_NSTATE; q++) {
        fig_num(d, json_object_get(st, rg_quantity_name((rg_quantity)q)));
        fig_num(d, json_object_get(se, rg_quantity_name((rg_quantity)q)));
    }
    fprintf(d, " %lld\n", (long long)json_integer_value(json_object_get(pt, "job")));
    return RG_EXIT_OK;
}

/* Fig. 2: x (beta, or alpha for the inset), the simulated N_r without the noise-limited
 * quantities (max_resolved) and over all five (max), then the job. */
static int row_relaxation(fig_opts *o, FILE *d, const json_t *pt, const char *x)
{
    json_t *doc = NULL;
    long long j = json_integer_value(json_object_get(pt, "job"));
    int ex = fig_fetch(o, &doc, "/v1/jobs/%lld/result", j);
    if (ex != RG_EXIT_OK)
        return ex;
    const json_t *nr = json_object_get(json_object_get(doc, "relaxation"), "N_r");
    o->nr_left_out += !(rg_client_number(json_object_get(nr, "max_resolved")) > 0);
    fig_num(d, json_object_get(pt, x));
    fig_num(d, json_object_get(nr, "max_resolved"));
    fig_num(d, json_object_get(nr, "max"));
    fprintf(d, " %lld ", j);
    /* Which quantities max_resolved is the maximum of (the others are noise-limited). */
    const json_t *lim = json_object_get(json_object_get(doc, "relaxation"), "noise_limited");
    int n = 0;
    for (int q = 0; q < RG_NSTATE; q++) {
        const char *qn = rg_quantity_name((rg_quantity)q);
        int limited = 0;
        size_t i;
        const json_t *v;
        json_array_foreach(lim, i, v) limited |= json_is_string(v) && !strcmp(json_string_value(v), qn);
        if (!limited)
            fprintf(d, "%s%s", n++ ? "," : "", qn);
    }
    fputs(n ? "\n" : "-\n", d);
    json_decref(doc);
    return RG_EXIT_OK;
}

static int row_nr_beta(fig_opts *o, FILE *d, const json_t *pt)
{
    return row_relaxation(o, d, pt, "beta");
}

static int row_nr_alpha(fig_opts *o, FILE *d, const json_t *pt)
{
    return row_relaxation(o, d, pt, "alpha");
}

/* Fig. 4: the histograms, index 0 "c phi_c phi_c_se", index 1 "w phi_w phi_w_se". */
static int fig4_sim(fig_opts *o, const sim_kind *k)
{
    json_t *job, *dist;
    FILE *d;
    int ex = fig_job_data(o, k, k->fig4_job, "/v1/jobs/%lld/distributions", "fig4", &job, &dist, &d);
    if (d == NULL)
        return ex;
    const json_t *h = json_object_get(dist, "histograms");
    fprintf(d, "# Fig. 4: %s job %lld at alpha = 0.9, beta = -0.75: the stored histograms over "
               "the stationary window; index 0: c phi_c phi_c_se, index 1: w phi_w phi_w_se\n",
            k->label, k->fig4_job);
    fig_params_comment(d, json_object_get(job, "params"));
    static const char *const cols[2][3] = {{"c", "phi_c", "phi_c_se"}, {"w", "phi_w", "phi_w_se"}};
    for (int b = 0; b < 2; b++) {
        if (b)
            fputs("\n\n", d);
        const json_t *x = json_object_get(h, cols[b][0]);
        for (size_t i = 0; i < json_array_size(x); i++) {
            for (int c = 0; c < 3; c++)
                fig_num(d, json_array_get(json_object_get(h, cols[b][c]), i));
            fputc('\n', d);
        }
    }
    fclose(d);
    json_decref(job);
    json_decref(dist);
    return RG_EXIT_OK;
}

/* ---- Fig. 1 */

int fig1_submit(fig_opts *o, sim_kind *k)
{
    return fig_submit_job(o, k, 0.7, -0.575, &k->fig1_job);
}

/* The theory document at (alpha, beta), each simulated kind's file written by sim, and the
 * theory's data file `name` opened on *d; NULL (nothing left open) on failure. */
static json_t *theory_and_sims(fig_opts *o, double alpha, double beta, double collisions,
                               int samples, int (*sim)(fig_opts *, const sim_kind *),
                               const char *name, FILE **d)
{
    json_t *doc = fig_theory(alpha, beta, collisions, samples);
    if (doc == NULL)
        return NULL;
    for (int i = 0; i < o->nkinds; i++)
        if (sim(o, &o->kinds[i]) != RG_EXIT_OK) {
            json_decref(doc);
            return NULL;
        }
    *d = fig_open(o, name);
    if (*d == NULL) {
        json_decref(doc);
        return NULL;
    }
    return doc;
}

int fig1_data(fig_opts *o)
{
    FILE *d;
    json_t *doc = theory_and_sims(o, 0.7, -0.575, 1000, 300, fig1_sim, "fig1.dat", &d);
    if (doc == NULL)
        return RG_EXIT_FAIL;
    const json_t *c = json_object_get(doc, "curves");
    fprintf(d, "# Fig. 1: GS evolution at alpha = 0.7, beta = -0.575, kappa = 0.4, theta0 = 1\n# N");
    for (int q = 0; q < RG_NSTATE; q++)
        fprintf(d, " %s", rg_quantity_name((rg_quantity)q));
    fputc('\n', d);
    size_t n = json_array_size(json_object_get(c, "N"));
    for (size_t i = 1; i < n; i++) { /* (N = 0 has no place on a log axis) */
        fprintf(d, "%.10g", json_number_value(json_array_get(json_object_get(c, "N"), i)));
        for (int q = 0; q < RG_NSTATE; q++)
            fprintf(d, " %.10g", json_number_value(json_array_get(
                                     json_object_get(c, rg_quantity_name((rg_quantity)q)), i)));
        fputc('\n', d);
    }
    fclose(d);
    json_decref(doc);
    return RG_EXIT_OK;
}

void fig1_script(FILE *gp, const fig_opts *o)
{
    fputs("# Fig. 1: theta and the cumulants vs N at alpha = 0.7, beta = -0.575\n", gp);
    fig_title_line(gp, o, "1,2", "Fig. 1, {/Symbol a} = 0.7, {/Symbol b} = -0.575");
    fputs("set logscale x\nset xlabel 'N (collisions per particle)'\nset key top left\n"
          "set xrange [0.01:1000]\nset grid\n"
          "set ylabel '{/Symbol q} = T_r/T_t'\n"
          "plot 'fig1.dat' using 1:2 with lines lw 2 lc 1 title '{/Symbol q}'",
          gp);
    /* (every 4th grid point: symbols that do not hide the lines) */
    fig_sim_plot(gp, o, "fig1", "every 4 using 1:2:3", "yerrorbars", 1);
    fig_sim_key(gp, o);
    fputs("\nset ylabel 'cumulants'\nset key top left\n"
          "plot 'fig1.dat' using 1:3 with lines lw 2 lc 1 title 'a_{20}', "
          "'' using 1:4 with lines lw 2 lc 2 title 'a_{02}', "
          "'' using 1:5 with lines lw 2 lc 3 title 'a_{11}', "
          "'' using 1:6 with lines lw 2 lc 4 title 'a_{00}^{(1)}'",
          gp);
    for (int q = 1; q < RG_NSTATE; q++) {
        char spec[64];
        snprintf(spec, sizeof spec, "every 4 using 1:%d:%d", 2 + 2 * q, 3 + 2 * q);
        fig_sim_plot(gp, o, "fig1", spec, "yerrorbars", q);
    }
    fig_sim_key(gp, o);
    fputs("\nunset multiplot\n", gp);
}

/* ---- Fig. 2 and Fig. 3: stationary states and relaxation over β (and α) */

#define NBETA 80

/* β grid from −0.99 to 1, denser near −1 where everything changes fast. */
static double beta_at(int k)
{
    double x = (double)k / (NBETA - 1); /* 0 … 1 */
    return -0.99 + 1.99 * x * x * (3.0 - 2.0 * x) * 0.35 + 1.99 * 0.65 * x;
}

/* One block of rows "beta theta a20 a02 a11 a00_1 N_r tau_slowest" for alpha; *nr_bad counts
 * the rows whose N_r is not positive. */
static int beta_block(FILE *d, double alpha, int *nr_bad)
{
    fprintf(d, "# alpha = %g: beta theta a20 a02 a11 a00_1 N_r tau_slowest\n", alpha);
    for (int k = 0; k < NBETA; k++) {
        double beta = beta_at(k);
        json_t *doc = fig_theory(alpha, beta, 10, 2);
        if (doc == NULL)
            return -1;
        fprintf(d, "%.6f", beta);
        for (int q = 0; q < RG_NSTATE; q++)
            fprintf(d, " %.10g", fig_get(doc, "stationary", rg_quantity_name((rg_quantity)q)));
        const json_t *r = json_object_get(doc, "relaxation");
        *nr_bad += !(fig_get(r, "N_r", "max") > 0);
        fprintf(d, " %.10g %.10g\n", fig_get(r, "N_r", "max"),
                json_number_value(json_object_get(r, "tau_slowest")));
        json_decref(doc);
    }
    fputs("\n\n", d);
    return 0;
}

static int stationary_data(fig_opts *o, const char *name)
{
    FILE *d = fig_open(o, name);
    if (d == NULL)
        return -1;
    fprintf(d, "# GS stationary states and relaxation periods vs beta (kappa = 0.4, theta0 = 1);"
               " index 0: alpha = 0.9, index 1: alpha = 0.7\n");
    int nr_bad = 0, bad = beta_block(d, 0.9, &nr_bad) || beta_block(d, 0.7, &nr_bad);
    if (strcmp(name, "fig2.dat") == 0) /* (Fig. 3 does not draw N_r) */
        o->nr_left_out += nr_bad;
    fclose(d);
    return bad ? -1 : 0;
}

int fig2_data(fig_opts *o)
{
    o->nr_left_out = 0;
    if (stationary_data(o, "fig2.dat"))
        return RG_EXIT_FAIL;
    FILE *d = fig_open(o, "fig2_inset.dat");
    if (d == NULL)
        return RG_EXIT_FAIL;
    fprintf(d, "# GS N_r vs alpha at beta = 0: alpha N_r tau_slowest\n");
    for (int k = 0; k <= 20; k++) {
        double alpha = k / 20.0;
        json_t *doc = fig_theory(alpha, 0.0, 10, 2);
        if (doc == NULL) {
            fclose(d);
            return RG_EXIT_FAIL;
        }
        const json_t *r = json_object_get(doc, "relaxation");
        o->nr_left_out += !(fig_get(r, "N_r", "max") > 0);
        fprintf(d, "%.4f %.10g %.10g\n", alpha, fig_get(r, "N_r", "max"),
                json_number_value(json_object_get(r, "tau_slowest")));
        json_decref(doc);
    }
    fclose(d);
    for (int i = 0; i < o->nkinds; i++) {
        const sim_kind *k = &o->kinds[i];
        char name[64], inset[64];
        fig_sim_file(name, sizeof name, "fig2", k);
        fig_sim_file(inset, sizeof inset, "fig2_inset", k);
        if (fig_sweep_data(o, k, k->sweep, name, "Fig. 2 (N_r from each job's result)",
                       "beta N_r(max_resolved) N_r(max) job resolved_quantities", 1,
                       row_nr_beta) != RG_EXIT_OK ||
            fig_sweep_data(o, k, k->inset_sweep, inset, "Fig. 2 inset, beta = 0",
                       "alpha N_r(max_resolved) N_r(max) job resolved_quantities", 0,
                       row_nr_alpha) != RG_EXIT_OK)
            return RG_EXIT_FAIL;
    }
    return RG_EXIT_OK;
}

void fig2_script(FILE *gp, const fig_opts *o)
{
    fputs("# Fig. 2: N_r vs beta; inset: N_r vs alpha at beta = 0. Simulated N_r leaves out the\n"
          "# quantities too noisy for the 5 % band (max_resolved; column 3 has the max of all)\n",
          gp);
    fig_title_line(gp, o, NULL, "Fig. 2, relaxation period N_r vs {/Symbol b}");
    fputs("set tmargin 3\nset logscale y\nset format y '10^{%L}'\nset xlabel '{/Symbol b}'\n"
          "set ylabel 'N_r'\nset grid\n"
          "set xrange [-1:1]\nset key top right\n",
          gp);
    /* Said under the plot, so that no point vanishes from the log axis unnoticed. */
    if (o->nr_left_out > 0)
        fprintf(gp, "set label 9 \"not drawn: %d point%s with N_r = 0 or NaN (nothing resolved; "
                    "the rows are in the .dat files)\" at screen 0.01, screen 0.025 font ',9'\n",
                o->nr_left_out, o->nr_left_out == 1 ? "" : "s");
    fputs("plot 'fig2.dat' index 0 using 1:7 with lines lw 2 lc 1 title 'N_r, {/Symbol a} = 0.9',"
          " '' index 1 using 1:7 with lines lw 2 lc 2 title 'N_r, {/Symbol a} = 0.7',"
          " '' index 0 using 1:8 with lines dt 2 lc 1 title '-1/Re(s), {/Symbol a} = 0.9',"
          " '' index 1 using 1:8 with lines dt 2 lc 2 title '-1/Re(s), {/Symbol a} = 0.7'",
          gp);
    fig_sim_plot(gp, o, "fig2", "index 0 using 1:2", "points", 1);
    fig_sim_plot(gp, o, "fig2", "index 1 using 1:2", "points", 2);
    fig_sim_key(gp, o);
    fputs("\nunset label 9\nset origin 0.42,0.42\nset size 0.36,0.36\nunset tmargin\nunset logscale y\nunset grid\n"
          "unset title\nset format y '%g'\n"
          "set xrange [0:1]\nset yrange [0:*]\nset xlabel '{/Symbol a}'\nset ylabel "
          "'N_r ({/Symbol b} = 0)'\nunset key\nset tics font ',9'\n"
          "set object 1 rectangle from graph 0,0 to graph 1,1 behind fc 'white' fs solid "
          "noborder\n"
          "plot 'fig2_inset.dat' using 1:2 with lines lw 2 lc 1",
          gp);
    fig_sim_plot(gp, o, "fig2_inset", "using 1:2", "points", 1);
    fputs("\nunset multiplot\n", gp);
}

int fig3_data(fig_opts *o)
{
    if (stationary_data(o, "fig3.dat"))
        return RG_EXIT_FAIL;
    /* Inset of (c): β_max(α), where the GS a02 peaks, by a fine scan in β. */
    FILE *d = fig_open(o, "fig3_betamax.dat");
    if (d == NULL)
        return RG_EXIT_FAIL;
    fprintf(d, "# GS beta_max(alpha): alpha beta_max a02_max\n");
    for (int k = 0; k <= 10; k++) {
        /* (at α = 1 nothing cools and a02 is flat: the last point is 0.95) */
        double alpha = k < 10 ? k / 10.0 : 0.95, best = -INFINITY, bmax = NAN;
        for (int j = 0; j <= 120; j++) {
            double beta = -0.99 + 0.99 * j / 120.0;
            json_t *doc = fig_theory(alpha, beta, 10, 2);
            if (doc == NULL) {
                fclose(d);
                return RG_EXIT_FAIL;
            }
            double a02 = fig_get(doc, "stationary", rg_quantity_name(RG_Q_A02));
            if (a02 > best)
                best = a02, bmax = beta;
            json_decref(doc);
        }
        fprintf(d, "%.3f %.6f %.10g\n", alpha, bmax, best);
    }
    fclose(d);
    for (int i = 0; i < o->nkinds; i++) {
        const sim_kind *k = &o->kinds[i];
        char name[64];
        fig_sim_file(name, sizeof name, "fig3", k);
        if (fig_sweep_data(o, k, k->sweep, name, "Fig. 3, stationary values",
                       "beta theta theta_se a20 a20_se a02 a02_se a11 a11_se a00_1 a00_1_se job",
                       1, row_stationary) != RG_EXIT_OK)
            return RG_EXIT_FAIL;
    }
    return RG_EXIT_OK;
}

void fig3_script(FILE *gp, const fig_opts *o)
{
    /* Columns of fig3_KIND.dat: θ 2:3, a20 4:5, a02 6:7, a11 8:9, a00_1 10:11. */
    fputs("# Fig. 3: the stationary state vs beta; inset of (c): beta_max(alpha) (GS)\n", gp);
    fig_title_line(gp, o, "2,2", "Fig. 3, the stationary state");
    /* (a), (b): three curves that cross everywhere: headroom above them holds the key, in a
     * row, so that it covers no curve and no point. */
    fputs("set xlabel '{/Symbol b}'\nset xrange [-1:1]\nset grid\n"
          "set offsets 0, 0, graph 0.3, 0\nset key inside top center horizontal samplen 2\n"
          "set title '(a) {/Symbol a} = 0.9'\n"
          "plot 'fig3.dat' index 0 using 1:3 w l lw 2 lc 1 t 'a_{20}', '' index 0 using 1:5 w l "
          "lw 2 lc 2 t 'a_{11}', '' index 0 using 1:6 w l lw 2 lc 3 t 'a_{00}^{(1)}'",
          gp);
    static const char *const q3[3] = {"using 1:4:5", "using 1:8:9", "using 1:10:11"};
    for (int b = 0; b < 2; b++) {
        if (b)
            fputs("\nset title '(b) {/Symbol a} = 0.7'\n"
                  "plot 'fig3.dat' index 1 using 1:3 w l lw 2 lc 1 t 'a_{20}', '' index 1 using "
                  "1:5 w l lw 2 lc 2 t 'a_{11}', '' index 1 using 1:6 w l lw 2 lc 3 t "
                  "'a_{00}^{(1)}'",
                  gp);
        for (int q = 0; q < 3; q++) {
            char spec[64];
            snprintf(spec, sizeof spec, "index %d %s", b, q3[q]);
            fig_sim_plot(gp, o, "fig3", spec, "yerrorbars", q + 1);
        }
        fig_sim_key(gp, o);
    }
    fputs("\nset title '(c) a_{02}'\nset offsets 0, 0, 0, 0\nset key inside top right vertical\n"
          "plot 'fig3.dat' index 0 using 1:4 w l lw 2 lc 1 t '{/Symbol a} = 0.9', '' index 1 "
          "using 1:4 w l lw 2 lc 2 t '{/Symbol a} = 0.7'",
          gp);
    fig_sim_plot(gp, o, "fig3", "index 0 using 1:6:7", "yerrorbars", 1);
    fig_sim_plot(gp, o, "fig3", "index 1 using 1:6:7", "yerrorbars", 2);
    fig_sim_key(gp, o);
    fputs("\nset title '(d) {/Symbol q}'\nset logscale y\n"
          "plot 'fig3.dat' index 0 using 1:2 w l lw 2 lc 1 t '{/Symbol a} = 0.9', '' index 1 "
          "using 1:2 w l lw 2 lc 2 t '{/Symbol a} = 0.7'",
          gp);
    fig_sim_plot(gp, o, "fig3", "index 0 using 1:2:3", "yerrorbars", 1);
    fig_sim_plot(gp, o, "fig3", "index 1 using 1:2:3", "yerrorbars", 2);
    fig_sim_key(gp, o);
    fputs("\nunset logscale y\n"
          "unset title\nset origin 0.27,0.14\nset size 0.21,0.22\nset xrange [0:1]\n"
          "set yrange [-1:0]\nset xlabel '{/Symbol a}' font ',9' offset 0,0.5\nset ylabel "
          "'{/Symbol b}_{max}' font ',9' offset 1.5,0\nset tics font ',8'\nunset key\n"
          "unset grid\nset object 1 rectangle from graph 0,0 to graph 1,1 behind fc 'white' "
          "fs solid noborder\n"
          "plot 'fig3_betamax.dat' using 1:2 w lp pt 7 ps 0.4\nunset multiplot\n",
          gp);
}

/* ---- Fig. 4 */

int fig4_data(fig_opts *o)
{
    FILE *d;
    json_t *doc = theory_and_sims(o, 0.9, -0.75, 10, 2, fig4_sim, "fig4.dat", &d);
    if (doc == NULL)
        return RG_EXIT_FAIL;
    const json_t *dist = json_object_get(doc, "distributions");
    fprintf(d, "# Fig. 4: GS marginals at alpha = 0.9, beta = -0.75 (a20 = %g, a02 = %g): x "
               "phi_c(c=x) phi_w(w=x) Maxwellian\n",
            fig_get(doc, "stationary", "a20"), fig_get(doc, "stationary", "a02"));
    size_t n = json_array_size(json_object_get(dist, "c"));
    for (size_t i = 0; i < n; i++) {
        double x = json_number_value(json_array_get(json_object_get(dist, "c"), i));
        fprintf(d, "%.6f %.10g %.10g %.10g\n", x,
                json_number_value(json_array_get(json_object_get(dist, "phi_c"), i)),
                json_number_value(json_array_get(json_object_get(dist, "phi_w"), i)),
                4.0 / sqrt(M_PI) * x * x * exp(-x * x));
    }
    fclose(d);
    json_decref(doc);
    return RG_EXIT_OK;
}

void fig4_script(FILE *gp, const fig_opts *o)
{
    fputs("# Fig. 4: the marginals at alpha = 0.9, beta = -0.75 (Maxwellian dashed)\n", gp);
    fig_title_line(gp, o, "1,2", "Fig. 4, marginals at {/Symbol a} = 0.9, {/Symbol b} = -0.75");
    fputs("set grid\nset xrange [0:4]\nset yrange [0:*]\nset xlabel 'c, w'\n"
          "set ylabel '{/Symbol f}'\n"
          "plot 'fig4.dat' using 1:2 w l lw 2 lc 1 t '{/Symbol f}_c', '' using 1:3 w l lw 2 lc 2 "
          "t '{/Symbol f}_w', '' using 1:4 w l dt 2 lc 'black' t 'Maxwellian'",
          gp);
    fig_sim_plot(gp, o, "fig4", "index 0 every 2 using 1:2:3", "yerrorbars", 1);
    fig_sim_plot(gp, o, "fig4", "index 1 every 2 using 1:2:3", "yerrorbars", 2);
    fig_sim_key(gp, o);
    /* (the tail panel reaches further when the simulations show how far the tails go) */
    fprintf(gp, "\nset logscale y\nset format y '10^{%%L}'\nset yrange [1e-8:2]\n"
                "set xrange [0:%d]\n"
                "plot 'fig4.dat' using 1:($2 > 0 ? $2 : 1/0) w l lw 2 lc 1 t '{/Symbol f}_c', '' "
                "using 1:($3 > 0 ? $3 : 1/0) w l lw 2 lc 2 t '{/Symbol f}_w', '' using 1:4 w l "
                "dt 2 lc 'black' t 'Maxwellian'",
            o->nkinds ? 8 : 5);
    fig_sim_plot(gp, o, "fig4", "index 0 using 1:($2 > 0 ? $2 : 1/0)", "points", 1);
    fig_sim_plot(gp, o, "fig4", "index 1 using 1:($2 > 0 ? $2 : 1/0)", "points", 2);
    fig_sim_key(gp, o);
    fputs("\nunset multiplot\n", gp);
}

