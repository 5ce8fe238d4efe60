/* figure.c — `roughgas figure 1|2|3|4|all`: the paper's four figures with this project's
 * Grad–Sonine numbers, rendered by gnuplot (Debian's gnuplot-nox).
 *
 * Every figure is computed by ordinary theory jobs through rg_job_run (no daemon needed) and
 * written as data files (.dat, one block per curve, gnuplot's `index`) and a gnuplot script
 * (.gp) next to the image, so that a user can restyle and plot again with `gnuplot figN.gp`.
 *   Fig. 1  θ and the four cumulants vs N at (α, β) = (0.7, −0.575)
 *   Fig. 2  N_r (the maximum over θ and the cumulants) and −1/Re(s) vs β at α = 0.9 and 0.7;
 *           inset: N_r vs α at β = 0
 *   Fig. 3  stationary a20, a11, a00⁽¹⁾ vs β at α = 0.9 (a) and 0.7 (b); a02 (c) with the inset
 *           β_max(α) where a02 peaks; θ (d)
 *   Fig. 4  the marginals φ_c, φ_w at (0.9, −0.75) beside the Maxwellian, log scale for the tail
 * Simulation points are not drawn by this command yet: the daemon's sweeps hold them (see the
 * README). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "client.h"
#include "job.h"
#include "quantity.h"

typedef struct {
    const char *dir, *format;
    int width, height;
} fig_opts;

/* A theory job's document, or NULL (error printed). */
static json_t *theory(double alpha, double beta, double collisions, int samples)
{
    char body[256];
    snprintf(body, sizeof body,
             "{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g,\"collisions\":%.17g,"
             "\"samples\":%d}",
             alpha, beta, collisions, samples);
    rg_params p;
    rg_error err;
    json_t *doc = NULL;
    if (rg_params_from_text(body, strlen(body), NULL, &p, &err) != RG_OK ||
        rg_job_run(&p, NULL, &doc, &err) != RG_OK) {
        rg_client_print_error(rg_status_name(err.code), err.message, err.field);
        return NULL;
    }
    return doc;
}

static double get(const json_t *o, const char *a, const char *b)
{
    const json_t *v = json_object_get(json_object_get(o, a), b);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static FILE *open_out(const fig_opts *o, const char *name)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", o->dir, name);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        char msg[1200];
        snprintf(msg, sizeof msg, "cannot write %s: %s", path, strerror(errno));
        rg_client_print_error("io_error", msg, "out");
    }
    return f;
}

/* The terminal line for the chosen format and size. */
static void terminal(FILE *gp, const fig_opts *o, const char *name)
{
    if (strcmp(o->format, "svg") == 0)
        fprintf(gp, "set terminal svg size %d,%d dynamic enhanced font 'Sans,12'\n", o->width,
                o->height);
    else if (strcmp(o->format, "pdf") == 0)
        fprintf(gp, "set terminal pdfcairo size %.2fin,%.2fin enhanced font 'Sans,10'\n",
                o->width / 100.0, o->height / 100.0);
    else
        fprintf(gp, "set terminal pngcairo size %d,%d enhanced font 'Sans,11'\n", o->width,
                o->height);
    fprintf(gp, "set output '%s.%s'\n", name, o->format);
}

/* Opens dir/name.gp with its terminal lines written (NULL: error printed). */
static FILE *script(const fig_opts *o, const char *name)
{
    char file[64];
    snprintf(file, sizeof file, "%s.gp", name);
    FILE *gp = open_out(o, file);
    if (gp)
        terminal(gp, o, name);
    return gp;
}

/* Runs gnuplot on dir/name.gp in dir. */
static int render(const fig_opts *o, const char *name)
{
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "cd '%s' && gnuplot '%s.gp'", o->dir, name);
    int rc = system(cmd);
    if (rc != 0) {
        char msg[1500];
        snprintf(msg, sizeof msg, "gnuplot failed on %s/%s.gp (exit %d): is gnuplot installed?",
                 o->dir, name, rc);
        rg_client_print_error("gnuplot_failed", msg, "");
        return RG_EXIT_FAIL;
    }
    printf("%s/%s.%s\n", o->dir, name, o->format);
    return RG_EXIT_OK;
}

/* ---- Fig. 1 */

static int figure1(const fig_opts *o)
{
    json_t *doc = theory(0.7, -0.575, 1000, 300);
    if (doc == NULL)
        return RG_EXIT_FAIL;
    FILE *d = open_out(o, "fig1.dat"), *gp = d ? script(o, "fig1") : NULL;
    if (gp == NULL) {
        if (d)
            fclose(d);
        json_decref(doc);
        return RG_EXIT_FAIL;
    }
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
    fprintf(gp, "set multiplot layout 1,2 title 'Fig. 1: GS theory at {/Symbol a} = 0.7, "
                "{/Symbol b} = -0.575 (uniform spheres)'\n"
                "set logscale x\nset xlabel 'N (collisions per particle)'\nset key top left\n"
                "set xrange [0.01:1000]\nset grid\n"
                "set ylabel '{/Symbol q} = T_r/T_t'\n"
                "plot 'fig1.dat' using 1:2 with lines lw 2 title '{/Symbol q}'\n"
                "set ylabel 'cumulants'\nset key top left\n"
                "plot 'fig1.dat' using 1:3 with lines lw 2 title 'a_{20}', "
                "'' using 1:4 with lines lw 2 title 'a_{02}', "
                "'' using 1:5 with lines lw 2 title 'a_{11}', "
                "'' using 1:6 with lines lw 2 title 'a_{00}^{(1)}'\n"
                "unset multiplot\n");
    fclose(gp);
    json_decref(doc);
    return render(o, "fig1");
}

/* ---- Fig. 2 and Fig. 3: stationary states and relaxation over β (and α) */

#define NBETA 80

/* β grid from −0.99 to 1, denser near −1 where everything changes fast. */
static double beta_at(int k)
{
    double x = (double)k / (NBETA - 1); /* 0 … 1 */
    return -0.99 + 1.99 * x * x * (3.0 - 2.0 * x) * 0.35 + 1.99 * 0.65 * x;
}

/* One block of rows "beta theta a20 a02 a11 a00_1 N_r tau_slowest" for alpha. */
static int beta_block(FILE *d, double alpha)
{
    fprintf(d, "# alpha = %g: beta theta a20 a02 a11 a00_1 N_r tau_slowest\n", alpha);
    for (int k = 0; k < NBETA; k++) {
        double beta = beta_at(k);
        json_t *doc = theory(alpha, beta, 10, 2);
        if (doc == NULL)
            return -1;
        fprintf(d, "%.6f", beta);
        for (int q = 0; q < RG_NSTATE; q++)
            fprintf(d, " %.10g", get(doc, "stationary", rg_quantity_name((rg_quantity)q)));
        const json_t *r = json_object_get(doc, "relaxation");
        fprintf(d, " %.10g %.10g\n", get(r, "N_r", "max"),
                json_number_value(json_object_get(r, "tau_slowest")));
        json_decref(doc);
    }
    fputs("\n\n", d);
    return 0;
}

static int stationary_data(const fig_opts *o, const char *name)
{
    FILE *d = open_out(o, name);
    if (d == NULL)
        return -1;
    fprintf(d, "# GS stationary states and relaxation periods vs beta (kappa = 0.4, theta0 = 1);"
               " index 0: alpha = 0.9, index 1: alpha = 0.7\n");
    int bad = beta_block(d, 0.9) || beta_block(d, 0.7);
    fclose(d);
    return bad ? -1 : 0;
}

static int figure2(const fig_opts *o)
{
    if (stationary_data(o, "fig2.dat"))
        return RG_EXIT_FAIL;
    FILE *d = open_out(o, "fig2_inset.dat");
    if (d == NULL)
        return RG_EXIT_FAIL;
    fprintf(d, "# GS N_r vs alpha at beta = 0: alpha N_r tau_slowest\n");
    for (int k = 0; k <= 20; k++) {
        double alpha = k / 20.0;
        json_t *doc = theory(alpha, 0.0, 10, 2);
        if (doc == NULL) {
            fclose(d);
            return RG_EXIT_FAIL;
        }
        const json_t *r = json_object_get(doc, "relaxation");
        fprintf(d, "%.4f %.10g %.10g\n", alpha, get(r, "N_r", "max"),
                json_number_value(json_object_get(r, "tau_slowest")));
        json_decref(doc);
    }
    fclose(d);
    FILE *gp = script(o, "fig2");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fprintf(gp, "set multiplot\nset title 'Fig. 2: relaxation period N_r (GS) vs {/Symbol b}'\n"
                "set logscale y\nset format y '10^{%%L}'\nset xlabel '{/Symbol b}'\n"
                "set ylabel 'N_r'\nset grid\n"
                "set xrange [-1:1]\nset key top right\n"
                "plot 'fig2.dat' index 0 using 1:7 with lines lw 2 title 'N_r, {/Symbol a} = 0.9',"
                " '' index 1 using 1:7 with lines lw 2 title 'N_r, {/Symbol a} = 0.7',"
                " '' index 0 using 1:8 with lines dt 2 title '-1/Re(s), {/Symbol a} = 0.9',"
                " '' index 1 using 1:8 with lines dt 2 title '-1/Re(s), {/Symbol a} = 0.7'\n"
                "set origin 0.42,0.42\nset size 0.36,0.36\nunset logscale y\nunset grid\n"
                "unset title\nset format y '%%g'\n"
                "set xrange [0:1]\nset yrange [0:*]\nset xlabel '{/Symbol a}'\nset ylabel "
                "'N_r ({/Symbol b} = 0)'\nunset key\nset tics font ',9'\n"
                "plot 'fig2_inset.dat' using 1:2 with lines lw 2\nunset multiplot\n");
    fclose(gp);
    return render(o, "fig2");
}

static int figure3(const fig_opts *o)
{
    if (stationary_data(o, "fig3.dat"))
        return RG_EXIT_FAIL;
    /* Inset of (c): β_max(α), where the GS a02 peaks, by a fine scan in β. */
    FILE *d = open_out(o, "fig3_betamax.dat");
    if (d == NULL)
        return RG_EXIT_FAIL;
    fprintf(d, "# GS beta_max(alpha): alpha beta_max a02_max\n");
    for (int k = 0; k <= 10; k++) {
        /* (at α = 1 nothing cools and a02 is flat: the last point is 0.95) */
        double alpha = k < 10 ? k / 10.0 : 0.95, best = -INFINITY, bmax = NAN;
        for (int j = 0; j <= 120; j++) {
            double beta = -0.99 + 0.99 * j / 120.0;
            json_t *doc = theory(alpha, beta, 10, 2);
            if (doc == NULL) {
                fclose(d);
                return RG_EXIT_FAIL;
            }
            double a02 = get(doc, "stationary", rg_quantity_name(RG_Q_A02));
            if (a02 > best)
                best = a02, bmax = beta;
            json_decref(doc);
        }
        fprintf(d, "%.3f %.6f %.10g\n", alpha, bmax, best);
    }
    fclose(d);
    FILE *gp = script(o, "fig3");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fprintf(gp,
            "set multiplot layout 2,2 title 'Fig. 3: stationary (hydrodynamic) state, GS theory'\n"
            "set xlabel '{/Symbol b}'\nset xrange [-1:1]\nset grid\nset key bottom right\n"
            "set title '(a) {/Symbol a} = 0.9'\n"
            "plot 'fig3.dat' index 0 using 1:3 w l lw 2 t 'a_{20}', '' index 0 using 1:5 w l lw 2 "
            "t 'a_{11}', '' index 0 using 1:6 w l lw 2 t 'a_{00}^{(1)}'\n"
            "set title '(b) {/Symbol a} = 0.7'\n"
            "plot 'fig3.dat' index 1 using 1:3 w l lw 2 t 'a_{20}', '' index 1 using 1:5 w l lw 2 "
            "t 'a_{11}', '' index 1 using 1:6 w l lw 2 t 'a_{00}^{(1)}'\n"
            "set title '(c) a_{02}'\nset key top right\n"
            "plot 'fig3.dat' index 0 using 1:4 w l lw 2 t '{/Symbol a} = 0.9', '' index 1 using "
            "1:4 w l lw 2 t '{/Symbol a} = 0.7'\n"
            "set title '(d) {/Symbol q}'\nset logscale y\n"
            "plot 'fig3.dat' index 0 using 1:2 w l lw 2 t '{/Symbol a} = 0.9', '' index 1 using "
            "1:2 w l lw 2 t '{/Symbol a} = 0.7'\nunset logscale y\n"
            "unset title\nset origin 0.27,0.14\nset size 0.21,0.22\nset xrange [0:1]\n"
            "set yrange [-1:0]\nset xlabel '{/Symbol a}' font ',9' offset 0,0.5\nset ylabel "
            "'{/Symbol b}_{max}' font ',9' offset 1.5,0\nset tics font ',8'\nunset key\n"
            "unset grid\nset object 1 rectangle from graph 0,0 to graph 1,1 behind fc 'white' "
            "fs solid noborder\n"
            "plot 'fig3_betamax.dat' using 1:2 w lp pt 7 ps 0.4\nunset multiplot\n");
    fclose(gp);
    return render(o, "fig3");
}

/* ---- Fig. 4 */

static int figure4(const fig_opts *o)
{
    json_t *doc = theory(0.9, -0.75, 10, 2);
    if (doc == NULL)
        return RG_EXIT_FAIL;
    FILE *d = open_out(o, "fig4.dat");
    if (d == NULL) {
        json_decref(doc);
        return RG_EXIT_FAIL;
    }
    const json_t *dist = json_object_get(doc, "distributions");
    fprintf(d, "# Fig. 4: GS marginals at alpha = 0.9, beta = -0.75 (a20 = %g, a02 = %g): x "
               "phi_c(c=x) phi_w(w=x) Maxwellian\n",
            get(doc, "stationary", "a20"), get(doc, "stationary", "a02"));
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
    FILE *gp = script(o, "fig4");
    if (gp == NULL)
        return RG_EXIT_FAIL;
    fprintf(gp, "set multiplot layout 1,2 title 'Fig. 4: marginal distributions at {/Symbol a} "
                "= 0.9, {/Symbol b} = -0.75 (GS; Maxwellian dashed)'\n"
                "set grid\nset xrange [0:4]\nset yrange [0:*]\nset xlabel 'c, w'\n"
                "set ylabel '{/Symbol f}'\n"
                "plot 'fig4.dat' using 1:2 w l lw 2 t '{/Symbol f}_c', '' using 1:3 w l lw 2 "
                "t '{/Symbol f}_w', '' using 1:4 w l dt 2 lc 'black' t 'Maxwellian'\n"
                "set logscale y\nset format y '10^{%%L}'\nset yrange [1e-8:2]\nset xrange [0:5]\n"
                "plot 'fig4.dat' using 1:($2 > 0 ? $2 : 1/0) w l lw 2 t '{/Symbol f}_c', '' using 1:($3 > 0 ? "
                "$3 : 1/0) w l lw 2 t '{/Symbol f}_w', '' using 1:4 w l dt 2 lc 'black' t "
                "'Maxwellian'\nunset multiplot\n");
    fclose(gp);
    return render(o, "fig4");
}

static int figure_usage(const char *why)
{
    rg_client_print_error("usage",
                          why ? why
                              : "roughgas figure 1|2|3|4|all [--out DIR] [--format png|svg|pdf] "
                                "[--width PX] [--height PX]",
                          "");
    return RG_EXIT_USAGE;
}

int rg_client_figure(int argc, char **argv)
{
    if (argc < 1)
        return figure_usage(NULL);
    fig_opts o = {".", "png", 1100, 620};
    for (int i = 1; i < argc; i++) {
        if (i + 1 >= argc)
            return figure_usage("every option takes a value");
        const char *a = argv[i], *v = argv[++i];
        if (strcmp(a, "--out") == 0)
            o.dir = v;
        else if (strcmp(a, "--format") == 0 && (!strcmp(v, "png") || !strcmp(v, "svg") ||
                                                 !strcmp(v, "pdf")))
            o.format = v;
        else if (strcmp(a, "--width") == 0 && atoi(v) >= 200 && atoi(v) <= 10000)
            o.width = atoi(v);
        else if (strcmp(a, "--height") == 0 && atoi(v) >= 150 && atoi(v) <= 10000)
            o.height = atoi(v);
        else
            return figure_usage(NULL);
    }
    if (mkdir(o.dir, 0755) != 0 && errno != EEXIST) {
        char msg[1200];
        snprintf(msg, sizeof msg, "cannot create %s: %s", o.dir, strerror(errno));
        rg_client_print_error("io_error", msg, "out");
        return RG_EXIT_FAIL;
    }
    const char *which = argv[0];
    int all = strcmp(which, "all") == 0, rc = RG_EXIT_OK, any = 0;
    int (*const figs[4])(const fig_opts *) = {figure1, figure2, figure3, figure4};
    for (int k = 0; k < 4; k++) {
        char name[2] = {(char)('1' + k), 0};
        if (all || strcmp(which, name) == 0) {
            any = 1;
            int r = figs[k](&o);
            if (r != RG_EXIT_OK)
                rc = r;
        }
    }
    return any ? rc : figure_usage("the figure is 1, 2, 3, 4 or all");
}
