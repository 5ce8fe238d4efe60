/* local.c — `roughgas run --local`: the same core call a daemon worker makes, in this process. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "client.h"
#include "job.h"
#include "params.h"

void rg_client_print_error(const char *code, const char *message, const char *field)
{
    json_t *e = json_pack("{s:{s:s,s:s,s:s}}", "error", "code", code, "message", message, "field",
                          field ? field : "");
    char *s = e ? json_dumps(e, JSON_COMPACT) : NULL;
    fprintf(stderr, "%s\n", s ? s : "{\"error\":{\"code\":\"out_of_memory\"}}");
    free(s);
    json_decref(e);
}

static int skipped(const char *name, const char *const *skip)
{
    for (; skip && *skip; skip++)
        if (strcmp(name, *skip) == 0)
            return 1;
    return 0;
}

json_t *rg_client_job_body(int argc, char **argv, const char *const *skip)
{
    if (argc >= 1 && strcmp(argv[argc - 1], "-") == 0) {
        json_error_t jerr;
        json_t *body = json_loadf(stdin, JSON_REJECT_DUPLICATES, &jerr);
        if (body == NULL) {
            char msg[256];
            snprintf(msg, sizeof msg, "malformed JSON on stdin at line %d column %d: %s",
                     jerr.line, jerr.column, jerr.text);
            rg_client_print_error("invalid_parameter", msg, "");
        }
        return body;
    }
    json_t *body = json_object();
    if (body == NULL)
        return NULL;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "--", 2) != 0 || i + 1 >= argc) {
            char msg[256];
            snprintf(msg, sizeof msg, "expected --name value, got \"%s\"", a);
            rg_client_print_error("usage", msg, "");
            json_decref(body);
            return NULL;
        }
        const char *name = a + 2, *val = argv[++i];
        if (skipped(name, skip))
            continue;
        char *end;
        double d = strtod(val, &end);
        json_t *v;
        if (*val != '\0' && *end == '\0' && isfinite(d)) {
            long long ll = strtoll(val, &end, 10);
            v = *end == '\0' ? json_integer(ll) : json_real(d);
        } else {
            v = json_string(val);
        }
        json_object_set_new(body, name, v);
    }
    if (json_object_get(body, "kind") == NULL)
        json_object_set_new(body, "kind", json_string("theory"));
    return body;
}

/* Progress on stderr, only for a person watching a terminal. */
typedef struct {
    int tty;
    double t0, last;
} progress_state;

static int show_progress(void *ctx, double fraction)
{
    progress_state *ps = ctx;
    double t = rg_client_now();
    if (!ps->tty || t - ps->last < 0.2)
        return 0;
    ps->last = t;
    double el = t - ps->t0;
    double eta = fraction > 0.0 ? el * (1.0 - fraction) / fraction : 0.0;
    fprintf(stderr, "\r%5.1f%%  elapsed %.1f s  eta %.1f s   ", 100.0 * fraction, el, eta);
    return 0;
}

int rg_client_run_local(int argc, char **argv)
{
    if (argc < 1 || strcmp(argv[0], "--local") != 0) {
        rg_client_print_error("usage", "only `roughgas run --local …` runs a job in-process; "
                                       "use `roughgas submit` for the daemon", "");
        return RG_EXIT_USAGE;
    }
    argc--, argv++;
    /* (--curves is csv or json: the command table's parser checked it) */
    const char *curves = NULL;
    for (int i = 0; i + 1 < argc; i++)
        if (strcmp(argv[i], "--curves") == 0)
            curves = argv[i + 1];
    static const char *const skip[] = {"curves", NULL};
    json_t *body = rg_client_job_body(argc, argv, skip);
    if (body == NULL)
        return RG_EXIT_USAGE;

    rg_params p;
    rg_error err;
    rg_error_clear(&err);
    rg_status s = rg_params_from_json(body, NULL, &p, &err);
    json_decref(body);
    if (s != RG_OK) {
        rg_client_print_error(rg_status_name(s), err.message, err.field);
        return RG_EXIT_USAGE;
    }
    progress_state ps = {isatty(STDERR_FILENO), rg_client_now(), 0.0};
    rg_hooks hooks = {show_progress, &ps};
    json_t *doc = NULL;
    s = rg_job_run(&p, &hooks, &doc, &err);
    if (ps.tty && ps.last > 0.0)
        fputs("\r\033[K", stderr);
    if (s != RG_OK) {
        rg_client_print_error(rg_status_name(s), err.message, err.field);
        return RG_EXIT_FAIL;
    }
    char *out = NULL;
    if (curves && strcmp(curves, "csv") == 0)
        out = rg_curves_csv(json_object_get(doc, "curves"), NULL);
    else if (curves)
        out = rg_json_dump(json_object_get(doc, "curves"));
    else
        out = rg_json_dump(doc);
    json_decref(doc);
    if (out == NULL) {
        rg_client_print_error("out_of_memory", "could not serialize the result", "");
        return RG_EXIT_FAIL;
    }
    fputs(out, stdout);
    if (out[0] && out[strlen(out) - 1] != '\n')
        fputc('\n', stdout);
    free(out);
    return RG_EXIT_OK;
}
