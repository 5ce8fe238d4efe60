/* figure_gnuplot.c — the gnuplot side of `roughgas figure`: the terminal of the chosen format,
 * the simulation clauses of the scripts, and the rendering. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "figure.h"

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

FILE *fig_script(const fig_opts *o, const char *name)
{
    char file[64];
    snprintf(file, sizeof file, "%s.gp", name);
    FILE *gp = fig_open(o, file);
    if (gp)
        terminal(gp, o, name);
    return gp;
}

int fig_render(const fig_opts *o, const char *name)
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

/* ---- the simulation clauses of the gnuplot scripts */

void fig_sim_plot(FILE *gp, const fig_opts *o, const char *prefix, const char *spec,
                  const char *with, int lc)
{
    for (int i = 0; i < o->nkinds; i++) {
        char file[64];
        fig_sim_file(file, sizeof file, prefix, &o->kinds[i]);
        fprintf(gp, ", '%s' %s with %s lc %d pt %d ps 0.7 notitle", file, spec, with, lc,
                o->kinds[i].pt);
    }
}

void fig_sim_key(FILE *gp, const fig_opts *o)
{
    for (int i = 0; i < o->nkinds; i++)
        fprintf(gp, ", 1/0 with points lc 'black' pt %d ps 0.7 title '%s'", o->kinds[i].pt,
                o->kinds[i].label);
}

void fig_title_line(FILE *gp, const fig_opts *o, const char *layout, const char *what)
{
    fprintf(gp, "set multiplot%s%s title \"%s: ", layout ? " layout " : "", layout ? layout : "",
            what);
    if (o->nkinds == 0) {
        fputs("GS theory\"\n", gp);
        return;
    }
    fputs("lines GS theory, symbols", gp);
    for (int i = 0; i < o->nkinds; i++)
        fprintf(gp, "%s %s", i ? " and" : "", o->kinds[i].label);
    fprintf(gp, " (%lld particles x %d replicas, N_{max} = %g)\"\n", o->particles, o->replicas,
            o->collisions);
}

