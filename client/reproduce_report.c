/* reproduce_report.c — the reproduction's three outputs from one set of records: claims.json
 * (for machines; docs/reproduction/claims.schema.json describes it), report.md and report.html
 * (one self-contained file: the figures inline as data: URIs). The two reports are written by
 * the same code, the markup chosen per format. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "figure.h"
#include "reproduce.h"

typedef struct {
    FILE *f;
    int html;
} out;

/* Text, escaped for HTML (Markdown: as it is, with | escaped in tables). */
static void text(out *o, const char *s)
{
    for (; s && *s; s++) {
        if (o->html && *s == '<')
            fputs("&lt;", o->f);
        else if (o->html && *s == '>')
            fputs("&gt;", o->f);
        else if (o->html && *s == '&')
            fputs("&amp;", o->f);
        else if (!o->html && *s == '|')
            fputs("\\|", o->f);
        else
            fputc(*s, o->f);
    }
}

static void heading(out *o, int level, const char *s)
{
    if (o->html) {
        fprintf(o->f, "<h%d>", level);
        text(o, s);
        fprintf(o->f, "</h%d>\n", level);
    } else {
        fprintf(o->f, "\n%.*s ", level, "####");
        text(o, s);
        fputs("\n\n", o->f);
    }
}

static void para(out *o, const char *label, const char *s)
{
    fputs(o->html ? "<p>" : "", o->f);
    if (label)
        fprintf(o->f, o->html ? "<b>%s</b> " : "**%s** ", label);
    text(o, s);
    fputs(o->html ? "</p>\n" : "\n\n", o->f);
}

static void row(out *o, const char *const *cells, int n, int head)
{
    if (o->html) {
        fputs("<tr>", o->f);
        for (int i = 0; i < n; i++) {
            fputs(head ? "<th>" : "<td>", o->f);
            text(o, cells[i]);
            fputs(head ? "</th>" : "</td>", o->f);
        }
        fputs("</tr>\n", o->f);
        return;
    }
    fputc('|', o->f);
    for (int i = 0; i < n; i++) {
        fputc(' ', o->f);
        text(o, cells[i]);
        fputs(" |", o->f);
    }
    fputc('\n', o->f);
    if (head) {
        fputc('|', o->f);
        for (int i = 0; i < n; i++)
            fputs("---|", o->f);
        fputc('\n', o->f);
    }
}

static void table_open(out *o)
{
    fputs(o->html ? "<table>\n" : "\n", o->f);
}

static void table_close(out *o)
{
    fputs(o->html ? "</table>\n" : "\n", o->f);
}

/* Where a number comes from: "job 17" or its canonical parameters, with the sizes. */
static void source_text(const json_t *num, char *buf, size_t size)
{
    const json_t *ref = json_object_get(num, "ref");
    if (ref == NULL) {
        const json_t *in = json_object_get(num, "inputs");
        size_t n = 0;
        n += (size_t)snprintf(buf, size, "%s; from",
                              json_string_value(json_object_get(num, "derived")));
        for (size_t i = 0; i < json_array_size(in) && n < size; i++) {
            const json_t *r = json_array_get(in, i);
            long long id = json_integer_value(json_object_get(r, "job"));
            if (id > 0)
                n += (size_t)snprintf(buf + n, size - n, " job %lld", id);
            else
                n += (size_t)snprintf(buf + n, size - n, " %s",
                                      json_string_value(json_object_get(r, "params")));
            if (i >= 7 && json_array_size(in) > 9) {
                snprintf(buf + n, n < size ? size - n : 0, " … (%zu jobs in claims.json)",
                         json_array_size(in));
                break;
            }
        }
        return;
    }
    long long id = json_integer_value(json_object_get(ref, "job"));
    const char *p = json_string_value(json_object_get(ref, "params"));
    if (id > 0)
        snprintf(buf, size, "job %lld (%s)", id, p ? p : "");
    else
        snprintf(buf, size, "%s", p ? p : "");
}

static void numbers(out *o, const char *method, const json_t *arr)
{
    if (json_array_size(arr) == 0)
        return;
    size_t i;
    const json_t *n;
    json_array_foreach(arr, i, n) {
        char v[96], src[1400];
        rp_fmt(v, sizeof v, n);
        source_text(n, src, sizeof src);
        const char *cells[4] = {method, json_string_value(json_object_get(n, "label")), v, src};
        row(o, cells, 4, 0);
    }
}

static void claim(out *o, const json_t *c)
{
    char h[200];
    snprintf(h, sizeof h, "Claim %d (%s): %s", (int)json_integer_value(json_object_get(c, "id")),
             json_string_value(json_object_get(c, "where")),
             json_string_value(json_object_get(c, "verdict")));
    heading(o, 3, h);
    para(o, "Statement:", json_string_value(json_object_get(c, "statement")));
    const json_t *p = json_object_get(c, "paper");
    char buf[400];
    if (json_is_number(json_object_get(p, "value")))
        snprintf(buf, sizeof buf, "%g (%s)", json_number_value(json_object_get(p, "value")),
                 json_string_value(json_object_get(p, "text")));
    else
        snprintf(buf, sizeof buf, "no number (a qualitative statement)");
    para(o, "The paper:", buf);
    snprintf(buf, sizeof buf, "%s.", json_string_value(json_object_get(c, "verdict")));
    const json_t *d = json_object_get(c, "differs_by");
    double dz = d ? rg_client_number(json_object_get(d, "se")) : NAN,
           dr = d ? rg_client_number(json_object_get(d, "relative")) : NAN;
    if (d && isfinite(dz))
        snprintf(buf, sizeof buf, "differs, by %.3g se and %.3g relative (the largest "
                                  "difference).",
                 dz, dr);
    else if (d)
        snprintf(buf, sizeof buf, "differs%s%.3g%s (a number without a standard error: a "
                                  "deterministic GS value or a condition).",
                 isfinite(dr) ? ", by " : "", isfinite(dr) ? dr : 0.0,
                 isfinite(dr) ? " relative" : "");
    if (json_object_get(c, "resolve_with"))
        snprintf(buf, sizeof buf, "not resolved at this size; it would take %s.",
                 json_string_value(json_object_get(c, "resolve_with")));
    para(o, "Verdict:", buf);
    para(o, "How it was judged:", json_string_value(json_object_get(c, "detail")));
    para(o, "Runs:", json_string_value(json_object_get(c, "runs")));
    table_open(o);
    static const char *const head[4] = {"method", "number", "value ± se", "stored job"};
    row(o, head, 4, 1);
    const json_t *nums = json_object_get(c, "numbers");
    numbers(o, "GS", json_object_get(nums, "gs"));
    numbers(o, "DSMC", json_object_get(nums, "dsmc"));
    numbers(o, "MD", json_object_get(nums, "md"));
    table_close(o);
}

static const char B64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/* dir/file as a data: URI (PNG), or a message when it cannot be read. */
static void image(out *o, const rp_ctx *c, const json_t *fig)
{
    const char *file = json_string_value(json_object_get(fig, "file"));
    heading(o, 3, json_string_value(json_object_get(fig, "title")));
    if (!o->html) {
        fprintf(o->f, "![%s](%s)\n\n", json_string_value(json_object_get(fig, "name")), file);
    } else {
        char path[1200];
        snprintf(path, sizeof path, "%s/%s", c->out, file);
        FILE *f = fopen(path, "rb");
        fputs("<img alt=\"", o->f);
        text(o, json_string_value(json_object_get(fig, "title")));
        fputs("\" src=\"data:image/png;base64,", o->f);
        unsigned char in[3];
        size_t n;
        while (f && (n = fread(in, 1, 3, f)) > 0) {
            unsigned v = (unsigned)in[0] << 16 | (n > 1 ? (unsigned)in[1] << 8 : 0) |
                         (n > 2 ? in[2] : 0);
            fputc(B64[v >> 18 & 63], o->f), fputc(B64[v >> 12 & 63], o->f);
            fputc(n > 1 ? B64[v >> 6 & 63] : '=', o->f), fputc(n > 2 ? B64[v & 63] : '=', o->f);
        }
        if (f)
            fclose(f);
        fputs("\">\n", o->f);
    }
    para(o, NULL, json_string_value(json_object_get(fig, "note")));
}

static void sizes(out *o, const rp_ctx *c)
{
    heading(o, 2, "Sizes");
    char buf[600];
    snprintf(buf, sizeof buf, "This report ran at --size %s, %s. The table is the one place "
                              "every run takes its size from (`roughgas help reproduce` prints "
                              "it too); each claim names the runs it uses.",
             c->size->name, c->run.conn ? "through the daemon's cache" : "in this process");
    para(o, NULL, buf);
    table_open(o);
    static const char *const head[7] = {"size", "DSMC particles x replicas",
                                        "DSMC stationary runs: precision fields",
                                        "MD particles x replicas, phi", "N_max",
                                        "single-replica runs", "estimate (two cores)"};
    row(o, head, 7, 1);
    for (const rp_size *s = rp_sizes; s->name; s++) {
        char a[64], b[96], n[96], seeds[16];
        snprintf(a, sizeof a, "%lld x %d", s->dsmc_particles, s->dsmc_replicas);
        snprintf(b, sizeof b, "%lld x %d, %g and %g", s->md_particles, s->md_replicas,
                 s->md_phi[0], s->md_phi[1]);
        snprintf(n, sizeof n, "%g x GS N_r in [%g, %g]; Fig. 1 to %g", s->nmax_factor,
                 s->nmax_min, s->nmax_cap, s->evo_nmax);
        snprintf(seeds, sizeof seeds, "%d", s->seeds);
        const char *cells[7] = {s->name, a, s->precision + 1, b, n, seeds, s->estimate};
        row(o, cells, 7, 0);
    }
    table_close(o);
}

static void summary(out *o, const rp_ctx *c)
{
    heading(o, 2, "Verdicts");
    table_open(o);
    static const char *const head[4] = {"claim", "where", "statement", "verdict"};
    row(o, head, 4, 1);
    int count[3] = {0, 0, 0};
    size_t i;
    const json_t *cl;
    json_array_foreach(c->claims, i, cl) {
        char id[16];
        snprintf(id, sizeof id, "%d", (int)json_integer_value(json_object_get(cl, "id")));
        const char *v = json_string_value(json_object_get(cl, "verdict"));
        count[strcmp(v, "reproduced") == 0 ? 0 : strcmp(v, "differs") == 0 ? 1 : 2]++;
        const char *cells[4] = {id, json_string_value(json_object_get(cl, "where")),
                                json_string_value(json_object_get(cl, "statement")), v};
        row(o, cells, 4, 0);
    }
    table_close(o);
    char buf[200];
    snprintf(buf, sizeof buf, "%d reproduced, %d differ, %d not resolved at this size.",
             count[0], count[1], count[2]);
    para(o, NULL, buf);
}

static void a02_section(out *o, const rp_ctx *c)
{
    heading(o, 2, "The a02 question");
    para(o, NULL, "The paper reads a02 ~ 3 at (0.9, -0.78) and ~ 1.5 at (0.7, -0.58). Below: "
                  "the stationary mean of the claims' run, the same at a quarter and four times "
                  "the particles and from theta0 = 10, MD at two densities, the two halves of "
                  "the window, and the distribution of single-time values. The single-time "
                  "values are one per grid point in the stationary window of each "
                  "single-replica run (the document keeps no per-replica curves; a run of one "
                  "replica has them).");
    const json_t *pts = json_object_get(c->a02, "points");
    size_t i;
    const json_t *p;
    json_array_foreach(pts, i, p) {
        char h[120];
        snprintf(h, sizeof h, "(%g, %g), paper ~%g", rg_client_number(json_object_get(p, "alpha")),
                 rg_client_number(json_object_get(p, "beta")),
                 rg_client_number(json_object_get(p, "paper")));
        heading(o, 3, h);
        table_open(o);
        static const char *const head[4] = {"method", "number", "value ± se", "stored job"};
        row(o, head, 4, 1);
        numbers(o, "DSMC/MD", json_object_get(p, "runs"));
        table_close(o);
        const json_t *s = json_object_get(p, "single_time");
        char buf[600];
        snprintf(buf, sizeof buf, "%d values from %d single-replica runs: mean %.4g, 10th "
                                  "percentile %.4g, median %.4g, 90th percentile %.4g, min "
                                  "%.4g, max %.4g, skewness %.3g.",
                 (int)json_integer_value(json_object_get(s, "values")),
                 (int)json_integer_value(json_object_get(s, "runs")), rp_doc_num(s, "mean"),
                 rp_doc_num(s, "q10"), rp_doc_num(s, "median"), rp_doc_num(s, "q90"),
                 rp_doc_num(s, "min"), rp_doc_num(s, "max"), rp_doc_num(s, "skewness"));
        para(o, "Single-time values:", buf);
    }
    para(o, "Independent evidence (quoted, not run here):",
         json_string_value(json_object_get(c->a02, "independent")));
    para(o, "What the evidence supports:",
         json_string_value(json_object_get(c->a02, "conclusion")));
    para(o, NULL, "No method was adjusted to match a figure.");
}

static void report(out *o, const rp_ctx *c)
{
    if (o->html)
        fputs("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
              "<title>roughgas: the paper reproduced</title>\n<style>body{font-family:sans-serif;"
              "max-width:1200px;margin:auto;padding:1em}table{border-collapse:collapse;"
              "margin:.5em 0}td,th{border:1px solid #bbb;padding:2px 6px;font-size:90%;"
              "vertical-align:top}td:last-child{font-family:monospace;font-size:75%;"
              "word-break:break-all}img{max-width:100%}</style></head><body>\n",
              o->f);
    heading(o, 1, "Role of roughness on the HCS of inelastic spheres (Vega Reyes, Santos & "
                  "Kremer, PRE 89, 020202(R), 2014), reproduced");
    para(o, NULL, "Each of the paper's 19 checkable statements with this project's Grad-Sonine "
                  "(GS), DSMC and event-driven MD numbers, each number with its standard error "
                  "across replicas and the stored job it comes from, and a verdict: reproduced, "
                  "differs (by how many se and how much relatively) or not_resolved at this size "
                  "(with the size that would resolve it). A noise-limited N_r is never shown as "
                  "a value. Verdict rule for a number x +- se against a target within a "
                  "tolerance: reproduced when |x - target| + 2 se <= tolerance, differs when "
                  "|x - target| - 2 se > tolerance, else not resolved; each claim states its "
                  "tolerances.");
    summary(o, c);
    sizes(o, c);
    heading(o, 2, "The claims");
    size_t i;
    const json_t *cl;
    json_array_foreach(c->claims, i, cl) claim(o, cl);
    a02_section(o, c);
    heading(o, 2, "Figures");
    const json_t *fg;
    json_array_foreach(c->figures, i, fg) image(o, c, fg);
    if (o->html)
        fputs("</body></html>\n", o->f);
}

int rp_write_reports(rp_ctx *c)
{
    json_t *sz = json_array();
    for (const rp_size *s = rp_sizes; s->name; s++)
        json_array_append_new(
            sz, json_pack("{s:s,s:I,s:i,s:I,s:i,s:[f,f],s:f,s:f,s:f,s:f,s:i,s:s,s:s}", "name",
                          s->name, "dsmc_particles", (json_int_t)s->dsmc_particles,
                          "dsmc_replicas", s->dsmc_replicas, "md_particles",
                          (json_int_t)s->md_particles, "md_replicas", s->md_replicas, "md_phi",
                          s->md_phi[0], s->md_phi[1], "nmax_factor", s->nmax_factor, "nmax_min",
                          s->nmax_min, "nmax_cap", s->nmax_cap, "evo_nmax", s->evo_nmax,
                          "seeds", s->seeds, "estimate", s->estimate, "precision",
                          s->precision + 1));
    json_t *jobs = json_array();
    for (int i = 0; jobs && i < c->run.n; i++)
        json_array_append_new(jobs, rp_job_ref(c->run.jobs[i]));
    json_t *doc = json_pack("{s:s,s:s,s:s,s:o,s:O,s:O,s:O,s:o}", "schema",
                            "roughgas-reproduction-1", "size", c->size->name, "mode",
                            c->run.conn ? "daemon" : "local", "sizes", sz, "claims", c->claims,
                            "a02_question", c->a02 ? c->a02 : json_null(), "figures", c->figures,
                            "jobs", jobs ? jobs : json_array());
    char path[1200];
    snprintf(path, sizeof path, "%s/claims.json", c->out);
    int bad = doc == NULL || json_dump_file(doc, path, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
    json_decref(doc);
    if (bad) {
        rg_client_print_error("io_error", "cannot write claims.json", "out");
        return RG_EXIT_FAIL;
    }
    for (int html = 0; html < 2; html++) {
        out o = {fig_open_in(c->out, html ? "report.html" : "report.md"), html};
        if (o.f == NULL)
            return RG_EXIT_FAIL;
        report(&o, c);
        if (fclose(o.f) != 0)
            return RG_EXIT_FAIL;
    }
    return RG_EXIT_OK;
}
