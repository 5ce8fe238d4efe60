/* reproduce_figures.c — the report's figures, drawn by gnuplot through the figure helpers of
 * figure.h (script, render, theory lines): Fig. 1 with DSMC and MD at both densities, Fig. 2
 * with every simulated N_r marked by its quantity, Fig. 3's a02 with a close-up around β_max,
 * Fig. 4's marginals, and the a02 question's distribution and running averages. The data files
 * (.dat) and scripts (.gp) stay beside the PNGs. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "figure.h"
#include "gs.h"
#include "reproduce.h"

static void add_figure(rp_ctx *c, const char *name, const char *title, const char *note)
{
    char file[64];
    snprintf(file, sizeof file, "%s.png", name);
    json_array_append_new(c->figures, json_pack("{s:s,s:s,s:s,s:s}", "name", name, "title", title,
                                                "file", file, "note", note));
}

/* A job's curves as "N q q_se …" rows (N > 0) into dir/name; 0 when written. */
static int curves_file(const fig_opts *o, const rp_job *j, const char *name)
{
    FILE *d = fig_open(o, name);
    if (d == NULL)
        return -1;
    fprintf(d, "# %s\n# N", j ? j->canon : "missing");
    for (int q = 0; q < 5; q++)
        fprintf(d, " %s %s_se", rp_state(q), rp_state(q));
    fputc('\n', d);
    const json_t *c = j && j->doc ? json_object_get(j->doc, "curves") : NULL;
    const json_t *N = json_object_get(c, "N");
    for (size_t i = 0; i < json_array_size(N); i++) {
        if (!(rg_client_number(json_array_get(N, i)) > 0))
            continue;
        fig_num(d, json_array_get(N, i));
        for (int q = 0; q < 5; q++) {
            char k[16];
            snprintf(k, sizeof k, "%s_se", rp_state(q));
            fig_num(d, json_array_get(json_object_get(c, rp_state(q)), i));
            fig_num(d, json_array_get(json_object_get(c, k), i));
        }
        fputc('\n', d);
    }
    fclose(d);
    return 0;
}

static int fig_evolution(rp_ctx *c, const fig_opts *o)
{
    rp_job *g = rp_gs_curves(c, 0.7, -0.575, c->size->evo_nmax, 61, "log");
    rp_job *js[3] = {rp_evo(c, "dsmc", 0), rp_evo(c, "md", c->size->md_phi[0]),
                     rp_evo(c, "md", c->size->md_phi[1])};
    static const char *const files[4] = {"r1_gs.dat", "r1_dsmc.dat", "r1_md0.dat", "r1_md1.dat"};
    if (curves_file(o, g, files[0]) || curves_file(o, js[0], files[1]) ||
        curves_file(o, js[1], files[2]) || curves_file(o, js[2], files[3]))
        return RG_EXIT_FAIL;
    FILE *gp = fig_script(o, "r1");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fprintf(gp, "set multiplot layout 1,2 title 'Fig. 1: alpha = 0.7, beta = -0.575 (lines GS; "
                "symbols DSMC and MD at phi = %g, %g)'\n"
                "set logscale x\nset xlabel 'N'\nset grid\nset key top left\n",
            c->size->md_phi[0], c->size->md_phi[1]);
    for (int panel = 0; panel < 2; panel++) {
        fprintf(gp, "set ylabel '%s'\nplot ", panel ? "cumulants" : "theta");
        int q0 = panel ? 1 : 0, q1 = panel ? 4 : 0;
        for (int q = q0; q <= q1; q++) {
            fprintf(gp, "%s'r1_gs.dat' using 1:%d w l lw 2 lc %d t '%s'", q > q0 ? ", " : "",
                    2 + 2 * q, q + 1, rp_state(q));
            static const int pt[3] = {4, 8, 10};
            for (int k = 0; k < 3; k++)
                fprintf(gp, ", '%s' every 3 using 1:%d:%d w yerrorbars lc %d pt %d ps 0.6 %s",
                        files[k + 1], 2 + 2 * q, 3 + 2 * q, q + 1, pt[k],
                        q == q0 ? (k == 0   ? "t 'DSMC'"
                                   : k == 1 ? "t 'MD phi 1'"
                                            : "t 'MD phi 2'")
                                : "notitle");
        }
        fputc('\n', gp);
    }
    fputs("unset multiplot\n", gp);
    fclose(gp);
    add_figure(c, "r1", "Fig. 1: the evolution at (0.7, -0.575)",
               "GS lines on the runs' own grid; DSMC and MD (two densities) with their errors "
               "across replicas, every third grid point.");
    return fig_render(o, "r1");
}

/* One (α, β) row of Fig. 2's simulated N_r: "beta q_index N_r job" per resolved quantity. */
static void nr_rows(FILE *d, const rp_job *j, double beta, int *left_out)
{
    for (int q = 0; q < 5; q++) {
        double x = rp_sim_nr(j, rp_state(q));
        if (isfinite(x))
            fprintf(d, "%.6g %d %.10g %lld\n", beta, q, x, j ? j->id : 0LL);
        else
            (*left_out)++;
    }
}

static int fig_relaxation(rp_ctx *c, const fig_opts *o)
{
    FILE *d = fig_open(o, "r2.dat"), *s = d ? fig_open(o, "r2_dsmc.dat") : NULL;
    if (s == NULL) {
        if (d)
            fclose(d);
        return RG_EXIT_FAIL;
    }
    int left_out = 0;
    fprintf(d, "# GS: beta N_r(theta a20 a02 a11 a00_1) max tau_slowest; index 0 alpha 0.9, 1 "
               "alpha 0.7\n");
    fprintf(s, "# DSMC: beta quantity(0 theta .. 4 a00_1) N_r job; resolved quantities only\n");
    for (int ia = 0; ia < 2; ia++) {
        for (int k = 0; k <= 40; k++) {
            double b = -0.97 + 1.97 * k / 40.0;
            json_t *doc = fig_theory(rp_alphas[ia], b, 10, 2);
            if (doc == NULL)
                continue;
            fprintf(d, "%.6g", b);
            for (int q = 0; q < 5; q++)
                fprintf(d, " %.8g",
                        fig_get(json_object_get(doc, "relaxation"), "N_r", rp_state(q)));
            fprintf(d, " %.8g %.8g\n", fig_get(json_object_get(doc, "relaxation"), "N_r", "max"),
                    rg_client_number(json_object_get(json_object_get(doc, "relaxation"),
                                                     "tau_slowest")));
            json_decref(doc);
        }
        fputs("\n\n", d);
        const double *B;
        int nb = rp_beta_grid(ia, &B);
        for (int ib = 0; ib < nb; ib++)
            nr_rows(s, rp_sim(c, "dsmc", rp_alphas[ia], B[ib], 0), B[ib], &left_out);
        fputs("\n\n", s);
    }
    fclose(d), fclose(s);
    FILE *gp = fig_script(o, "r2");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fprintf(gp, "set multiplot layout 1,2 title 'Fig. 2: N_r vs beta (lines GS per quantity, "
                "thick: their max; symbols DSMC, one per resolved quantity; %d noise-limited or "
                "too short left out)'\nset logscale y\nset grid\nset xlabel 'beta'\n"
                "set ylabel 'N_r'\nset key top right font ',9'\n",
            left_out);
    static const int pt[5] = {5, 7, 9, 11, 13};
    for (int ia = 0; ia < 2; ia++) {
        fprintf(gp, "set title 'alpha = %g'\nplot 'r2.dat' index %d using 1:7 w l lw 3 lc "
                    "'black' t 'GS max'",
                rp_alphas[ia], ia);
        for (int q = 0; q < 5; q++)
            fprintf(gp, ", 'r2.dat' index %d using 1:%d w l lw 1 lc %d notitle, "
                        "'r2_dsmc.dat' index %d using 1:($2 == %d ? $3 : 1/0) w p pt %d lc %d "
                        "ps 1 t 'DSMC %s'",
                    ia, 2 + q, q + 1, ia, q, pt[q], q + 1, rp_state(q));
        fputc('\n', gp);
    }
    fputs("unset multiplot\n", gp);
    fclose(gp);
    char note[300];
    snprintf(note, sizeof note,
             "Every simulated N_r is marked by the quantity it belongs to; %d N_r were left "
             "out: noise-limited (their noise not well inside the 5 %% band) or from a run too "
             "short for its window to start past twice the GS N_r.",
             left_out);
    add_figure(c, "r2", "Fig. 2: N_r against beta, per quantity", note);
    return fig_render(o, "r2");
}

/* Fig. 3's a02: stationary a02 "beta a02 se job" of a kind at α. */
static void a02_rows(rp_ctx *c, FILE *d, const char *kind, int ia, double phi)
{
    const double *B;
    int nb = rp_beta_grid(ia, &B);
    for (int ib = 0; ib < nb; ib++) {
        if (strcmp(kind, "md") == 0 && fabs(B[ib] - rp_peak_beta[ia]) > 1e-9)
            continue; /* (MD runs only at the paper's beta_max) */
        rp_job *j = rp_sim(c, kind, rp_alphas[ia], B[ib], phi);
        if (j == NULL || j->doc == NULL)
            continue;
        fprintf(d, "%.6g %.10g %.10g %lld\n", B[ib], rp_doc_num(j->doc, "stationary.a02"),
                rp_doc_num(j->doc, "stationary_se.a02"), j->id);
    }
    fputs("\n\n", d);
}

static int fig_a02(rp_ctx *c, const fig_opts *o)
{
    FILE *d = fig_open(o, "r3.dat");
    if (d == NULL)
        return RG_EXIT_FAIL;
    fprintf(d, "# GS stationary a02: beta a02; index 0 alpha 0.9, 1 alpha 0.7\n");
    for (int ia = 0; ia < 2; ia++) {
        for (int k = 0; k <= 60; k++) {
            double b = -0.97 + 1.97 * k / 60.0;
            json_t *doc = fig_theory(rp_alphas[ia], b, 10, 2);
            if (doc)
                fprintf(d, "%.6g %.8g\n", b, fig_get(doc, "stationary", "a02"));
            json_decref(doc);
        }
        fputs("\n\n", d);
    }
    fclose(d);
    static const char *const kinds[3] = {"r3_dsmc.dat", "r3_md0.dat", "r3_md1.dat"};
    for (int k = 0; k < 3; k++) {
        FILE *s = fig_open(o, kinds[k]);
        if (s == NULL)
            return RG_EXIT_FAIL;
        fprintf(s, "# beta a02 a02_se job; index 0 alpha 0.9, 1 alpha 0.7\n");
        for (int ia = 0; ia < 2; ia++)
            a02_rows(c, s, k ? "md" : "dsmc", ia, k ? c->size->md_phi[k - 1] : 0);
        fclose(s);
    }
    FILE *gp = fig_script(o, "r3");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fputs("set multiplot layout 1,3 title 'Fig. 3(c): stationary a02 (lines GS; squares DSMC; "
          "triangles MD at two densities; stars the paper reading)'\nset grid\n"
          "set xlabel 'beta'\nset ylabel 'a02'\nset key top right font ',9'\n"
          "$paper << EOD\n-0.78 3.0\n\n\n-0.58 1.5\nEOD\n"
          "set title 'all beta'\nset xrange [-1:1]\n"
          "plot 'r3.dat' index 0 w l lw 2 lc 1 t 'GS 0.9', '' index 1 w l lw 2 lc 2 t 'GS 0.7', "
          "'r3_dsmc.dat' index 0 u 1:2:3 w yerrorbars pt 5 lc 1 t 'DSMC 0.9', '' index 1 u 1:2:3 "
          "w yerrorbars pt 5 lc 2 t 'DSMC 0.7', $paper index 0 w p pt 3 ps 2 lc 1 t 'paper', "
          "$paper index 1 "
          "w p pt 3 ps 2 lc 2 notitle\n",
          gp);
    for (int ia = 0; ia < 2; ia++)
        fprintf(gp, "set title 'close-up, alpha = %g'\nset xrange [%g:%g]\nset yrange [0:*]\n"
                    "plot 'r3.dat' index %d w l lw 2 lc %d t 'GS', 'r3_dsmc.dat' index %d u "
                    "1:2:3 w yerrorbars pt 5 lc %d t 'DSMC', 'r3_md0.dat' index %d u 1:2:3 w "
                    "yerrorbars pt 9 lc 'black' t 'MD phi 1', 'r3_md1.dat' index %d u 1:2:3 w "
                    "yerrorbars pt 11 lc 'gray30' t 'MD phi 2', $paper index %d w p pt 3 ps 2 "
                    "lc %d t 'paper'\n",
                rp_alphas[ia], rp_peak_beta[ia] - 0.12, rp_peak_beta[ia] + 0.12, ia, ia + 1, ia,
                ia + 1, ia, ia, ia, ia + 1);
    fputs("unset multiplot\n", gp);
    fclose(gp);
    add_figure(c, "r3", "Fig. 3(c): stationary a02 against beta, with close-ups at beta_max",
               "The beta grid passes through the paper's beta_max points (-0.78 at alpha 0.9, "
               "-0.58 at 0.7); MD runs at those two points only.");
    return fig_render(o, "r3");
}

static int hist_file(const fig_opts *o, const rp_job *j, const char *name)
{
    FILE *d = fig_open(o, name);
    if (d == NULL)
        return -1;
    const json_t *h = j && j->doc ? json_object_get(j->doc, "histograms") : NULL;
    fprintf(d, "# %s\n# index 0: c phi_c se; index 1: w phi_w se\n", j ? j->canon : "missing");
    for (int b = 0; b < 2; b++) {
        const char *x = b ? "w" : "c", *p = b ? "phi_w" : "phi_c", *s = b ? "phi_w_se" : "phi_c_se";
        for (size_t i = 0; i < json_array_size(json_object_get(h, x)); i++) {
            fig_num(d, json_array_get(json_object_get(h, x), i));
            fig_num(d, json_array_get(json_object_get(h, p), i));
            fig_num(d, json_array_get(json_object_get(h, s), i));
            fputc('\n', d);
        }
        fputs("\n\n", d);
    }
    fclose(d);
    return 0;
}

static int fig_marginals(rp_ctx *c, const fig_opts *o)
{
    rp_job *js[3];
    rp_fig4_runs(c, js);
    rp_job *g = rp_gs(c, 0.9, -0.75);
    static const char *const files[3] = {"r4_dsmc.dat", "r4_md0.dat", "r4_md1.dat"};
    for (int k = 0; k < 3; k++)
        if (hist_file(o, js[k], files[k]))
            return RG_EXIT_FAIL;
    FILE *d = fig_open(o, "r4.dat");
    if (d == NULL)
        return RG_EXIT_FAIL;
    rg_gs_state st = {0};
    if (g && g->doc) {
        st.theta = rp_doc_num(g->doc, "stationary.theta");
        st.a20 = rp_doc_num(g->doc, "stationary.a20");
        st.a11 = rp_doc_num(g->doc, "stationary.a11");
        st.a00_1 = rp_doc_num(g->doc, "stationary.a00_1");
        st.a02 = rp_doc_num(g->doc, "stationary.a02");
    }
    rg_gs_state emp = st;
    emp.a02 = js[0] && js[0]->doc ? rp_doc_num(js[0]->doc, "stationary.a02") : NAN;
    fprintf(d, "# x GS_phi_c GS_phi_w GS_phi_w(a02 = DSMC %g) Maxwellian\n", emp.a02);
    for (int i = 0; i <= 300; i++) {
        double x = 8.0 * i / 300, pc, pw, ec, ew;
        rg_gs_marginals(&st, &x, 1, &pc, &pw);
        rg_gs_marginals(&emp, &x, 1, &ec, &ew);
        fprintf(d, "%.5g %.8g %.8g %.8g %.8g\n", x, pc, pw, ew, rp_maxwell(x));
    }
    fclose(d);
    FILE *gp = fig_script(o, "r4");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fputs("set multiplot layout 1,2 title 'Fig. 4: marginals at alpha = 0.9, beta = -0.75'\n"
          "set grid\nset xlabel 'c, w'\nset xrange [0:3.5]\nset key top right font ',9'\n"
          "plot 'r4.dat' u 1:2 w l lw 2 lc 1 t 'GS phi_c', '' u 1:3 w l lw 2 lc 2 t 'GS phi_w', "
          "'' u 1:4 w l dt 2 lc 2 t 'GS phi_w, DSMC a02', '' u 1:5 w l dt 3 lc 'black' t "
          "'Maxwellian', 'r4_dsmc.dat' index 0 every 3 w yerrorbars pt 4 lc 1 t 'DSMC phi_c', "
          "'' index 1 every 3 w yerrorbars pt 1 lc 2 t 'DSMC phi_w', 'r4_md0.dat' index 1 every "
          "3 w p pt 2 lc 'black' t 'MD phi_w, phi 1', 'r4_md1.dat' index 1 every 3 w p pt 6 lc "
          "'gray30' t 'MD phi_w, phi 2'\n"
          "set logscale y\nset format y '10^{%L}'\nset xrange [0:12]\nset yrange [1e-9:2]\n"
          "set xlabel 'w'\nplot 'r4.dat' u 1:($3 > 0 ? $3 : 1/0) w l lw 2 lc 2 t 'GS phi_w', "
          "'' u 1:5 w l dt 3 lc 'black' t 'Maxwellian', 'r4_dsmc.dat' index 1 u 1:($2 > 0 ? $2 : "
          "1/0) w p pt 1 lc 2 t 'DSMC', 'r4_md0.dat' index 1 u 1:($2 > 0 ? $2 : 1/0) w p pt 2 lc "
          "'black' t 'MD phi 1', 'r4_md1.dat' index 1 u 1:($2 > 0 ? $2 : 1/0) w p pt 6 lc "
          "'gray30' t 'MD phi 2'\nunset multiplot\n",
          gp);
    fclose(gp);
    add_figure(c, "r4", "Fig. 4: the marginals phi_c, phi_w at (0.9, -0.75)",
               "The stored histograms over each run's window; GS with its own a02 and with the "
               "DSMC a02; the right panel shows the tail of phi_w on a log scale.");
    return fig_render(o, "r4");
}

/* The a02 question: the single-time values' distribution, and the running mean of a02 from the
 * window's start against N for the sized runs. */
static int fig_a02_question(rp_ctx *c, const fig_opts *o)
{
    FILE *h = fig_open(o, "r5_hist.dat"), *r = h ? fig_open(o, "r5_running.dat") : NULL;
    if (r == NULL) {
        if (h)
            fclose(h);
        return RG_EXIT_FAIL;
    }
    fprintf(h, "# single-time a02 values: bin_centre density; index 0 (0.9,-0.78), 1 "
               "(0.7,-0.58)\n");
    fprintf(r, "# running mean of a02 from the window's start: N mean; per point 4 blocks: "
               "the claims' run, 1/4 and 4x the particles, theta0 = 10\n");
    const json_t *pts = json_object_get(c->a02, "points");
    for (int ia = 0; ia < 2; ia++) {
        const json_t *v = json_object_get(json_array_get(pts, (size_t)ia), "single_values");
        size_t n = json_array_size(v);
        double lo = n ? rg_client_number(json_array_get(v, 0)) : 0,
               hi = n ? rg_client_number(json_array_get(v, n - 1)) : 1;
        int bins = 40;
        double w = hi > lo ? (hi - lo) / bins : 1, cnt[40] = {0};
        for (size_t i = 0; i < n; i++) {
            int k = (int)((rg_client_number(json_array_get(v, i)) - lo) / w);
            cnt[k < 0 ? 0 : k >= bins ? bins - 1 : k] += 1;
        }
        for (int k = 0; k < bins && n; k++)
            fprintf(h, "%.6g %.6g\n", lo + (k + 0.5) * w, cnt[k] / (double)n / w);
        fputs("\n\n", h);
        const json_t *runs = json_object_get(json_array_get(pts, (size_t)ia), "runs");
        for (int k = 0; k < 4; k++) {
            const json_t *ref = json_object_get(json_array_get(runs, (size_t)k), "ref");
            const char *canon = json_string_value(json_object_get(ref, "params"));
            rp_job *j = NULL;
            for (int m = 0; canon && m < c->run.n; m++)
                if (strcmp(c->run.jobs[m]->canon, canon) == 0)
                    j = c->run.jobs[m];
            const json_t *cv = j && j->doc ? json_object_get(j->doc, "curves") : NULL;
            double from = j && j->doc ? rp_doc_num(j->doc, "average_window.from") : NAN, s = 0;
            int cntp = 0;
            for (size_t i = 0; i < json_array_size(json_object_get(cv, "N")); i++) {
                double N = rg_client_number(json_array_get(json_object_get(cv, "N"), i));
                double x = rg_client_number(json_array_get(json_object_get(cv, "a02"), i));
                if (N >= from && isfinite(x))
                    s += x, cntp++, fprintf(r, "%.6g %.8g\n", N, s / cntp);
            }
            fputs("\n\n", r);
        }
    }
    fclose(h), fclose(r);
    FILE *gp = fig_script(o, "r5");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fprintf(gp, "set multiplot layout 1,3 title 'The a02 question: single-time values (%d "
                "single-replica runs per point) and running means'\nset grid\n"
                "set key top right font ',9'\nset title 'single-time a02'\nset xlabel 'a02'\n"
                "set ylabel 'density'\nset xrange [0:*]\n$paper << EOD\n3 0\n1.5 0\nEOD\n"
                "set arrow 1 from 3,graph 0 to 3,graph 1 nohead lc 1 dt 2\n"
                "set arrow 2 from 1.5,graph 0 to 1.5,graph 1 nohead lc 2 dt 2\n"
                "plot 'r5_hist.dat' index 0 w histeps lw 2 lc 1 t '(0.9, -0.78); paper 3', '' "
                "index 1 w histeps lw 2 lc 2 t '(0.7, -0.58); paper 1.5', $paper w p pt 3 ps 2 "
                "lc 'black' t 'the paper readings'\nunset arrow\nset autoscale x\n",
            c->size->seeds);
    for (int ia = 0; ia < 2; ia++)
        fprintf(gp, "set title 'running mean, (%g, %g)'\nset xlabel 'N (end of the average)'\n"
                    "set ylabel 'mean a02 from the window start'\n"
                    "plot 'r5_running.dat' index %d w l lw 2 lc 1 t 'claims run', '' index %d w "
                    "l lc 2 t '1/4 particles', '' index %d w l lc 3 t '4x particles', '' index "
                    "%d w l lc 4 t 'theta0 = 10', %g w l dt 2 lc 'black' t 'paper'\n",
                rp_alphas[ia], rp_peak_beta[ia], 4 * ia, 4 * ia + 1, 4 * ia + 2, 4 * ia + 3,
                ia ? 1.5 : 3.0);
    fputs("unset multiplot\n", gp);
    fclose(gp);
    add_figure(c, "r5", "The a02 question",
               "Left: the distribution of single-time a02 values (one per grid point of the "
               "window of each single-replica run; successive points of one run are "
               "correlated). Middle, right: the running mean of the replica-mean a02 from the "
               "window's start against the end of the average, for the particle numbers and "
               "starts of the section.");
    return fig_render(o, "r5");
}

int rp_figures(rp_ctx *c)
{
    fig_opts o;
    memset(&o, 0, sizeof o);
    o.dir = c->out, o.format = "png", o.width = 1400, o.height = 560;
    int (*const figs[])(rp_ctx *, const fig_opts *) = {fig_evolution, fig_relaxation, fig_a02,
                                                       fig_marginals, fig_a02_question};
    for (size_t k = 0; k < sizeof figs / sizeof *figs; k++) {
        int ex = figs[k](c, &o);
        if (ex != RG_EXIT_OK)
            return ex;
    }
    return RG_EXIT_OK;
}
