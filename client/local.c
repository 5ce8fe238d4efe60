/* local.c — `roughgas run --local`: the same core call a daemon worker makes, in this process. */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "checkpoint.h"
#include "client.h"
#include "job.h"
#include "params.h"

/* An executor that runs this on a compute node (roughgasd --executor slurm) adds fields to the
 * job that are not parameters: executor_nonce, echoed into what the run writes (its result or
 * its error) so that the daemon knows them for this run's; executor_progress, a file the
 * progress is written to (temp + rename, at most once a second); executor_checkpoint, the job's
 * checkpoint file (core/checkpoint.h), resumed from when it is there and saved every
 * executor_checkpoint_seconds and at SIGTERM (Slurm's preemption and time limit), so that a
 * task run again continues where the last one saved. */
#define NONCE_KEY "executor_nonce"
#define PROGRESS_KEY "executor_progress"
#define CKPT_KEY "executor_checkpoint"
#define CKPT_EVERY_KEY "executor_checkpoint_seconds"
#define PROGRESS_EVERY 1.0

/* {"error":{…}} on stderr, with the run's nonce when it has one. */
static void print_error_doc(const char *code, const char *message, const char *field,
                            json_t *nonce)
{
    json_t *e = json_pack("{s:{s:s,s:s,s:s}}", "error", "code", code, "message", message, "field",
                          field ? field : "");
    if (e && nonce)
        json_object_set(e, NONCE_KEY, nonce);
    char *s = e ? json_dumps(e, JSON_COMPACT) : NULL;
    fprintf(stderr, "%s\n", s ? s : "{\"error\":{\"code\":\"out_of_memory\"}}");
    free(s);
    json_decref(e);
}

void rg_client_print_error(const char *code, const char *message, const char *field)
{
    print_error_doc(code, message, field, NULL);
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

/* Progress on stderr, only for a person watching a terminal; and into the executor's file. */
typedef struct {
    int tty;
    double t0, last;
    const char *file; /* executor_progress, or NULL */
    json_t *nonce;
    double written, t1, f1; /* t1 > 0: the first report with work done (for the daemon's ETA) */
    int ck_on;              /* executor_checkpoint given */
    int stop_saved;         /* the save at SIGTERM was made */
    rg_ckpt_session ck;
} progress_state;

/* SIGTERM with a checkpoint to write: save, then stop (the run then fails as cancelled). */
static volatile sig_atomic_t terminated;

static void on_sigterm(int sig)
{
    (void)sig;
    terminated = 1;
}

/* {"progress","seconds","first":[t1,f1]|null,"executor_nonce"}, seconds since the start. */
static void write_progress(progress_state *ps, double t, double fraction)
{
    if (ps->t1 == 0.0 && fraction > 0.0)
        ps->t1 = t - ps->t0, ps->f1 = fraction;
    if (t - ps->written < PROGRESS_EVERY)
        return;
    ps->written = t;
    json_t *o = json_pack("{s:f,s:f,s:o}", "progress", fraction, "seconds", t - ps->t0, "first",
                          ps->t1 > 0.0 ? json_pack("[f,f]", ps->t1, ps->f1) : json_null());
    if (o && ps->nonce)
        json_object_set(o, NONCE_KEY, ps->nonce);
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", ps->file);
    /* Best effort: a progress file that cannot be written costs the display, not the run. */
    if (o && json_dump_file(o, tmp, JSON_COMPACT) == 0)
        rename(tmp, ps->file);
    json_decref(o);
}

static int checkpoint_due(void *ctx)
{
    progress_state *ps = ctx;
    if (terminated)
        return !ps->stop_saved;
    return rg_ckpt_due(&ps->ck);
}

static int checkpoint_save(void *ctx, const void *state, size_t len)
{
    progress_state *ps = ctx;
    rg_error err;
    rg_error_clear(&err);
    ps->stop_saved = terminated != 0;
    if (rg_ckpt_save(&ps->ck, state, len, &err) != RG_OK) {
        fprintf(stderr, "roughgas: checkpoint not saved: %s\n", err.message);
        return 1;
    }
    return 0;
}

static void checkpoint_refused(void *ctx, const char *why)
{
    progress_state *ps = ctx;
    fprintf(stderr, "roughgas: checkpoint %s refused by the engine (%s): starting from zero\n",
            ps->ck.path, why);
    rg_checkpoint_remove(ps->ck.path, NULL);
}

/* The executor's checkpoint, when it gave one: read (resumed from, or refused and removed)
 * and the hooks set. */
static void checkpoint_start(progress_state *ps, const char *path, double every,
                             const rg_params *p, rg_hooks *hooks)
{
    rg_error err;
    rg_error_clear(&err);
    ps->ck_on = 1;
    if (rg_ckpt_begin(&ps->ck, path, p, every, &err) != RG_OK)
        fprintf(stderr, "roughgas: %s: starting from zero\n", err.message);
    else if (ps->ck.resume)
        fprintf(stderr, "roughgas: resuming from the checkpoint %s (%zu bytes)\n", path,
                ps->ck.resume_len);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_sigterm;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    hooks->checkpoint_due = checkpoint_due;
    hooks->checkpoint = checkpoint_save;
    hooks->resume = ps->ck.resume;
    hooks->resume_len = ps->ck.resume_len;
    hooks->resume_refused = checkpoint_refused;
}

static int show_progress(void *ctx, double fraction)
{
    progress_state *ps = ctx;
    if (terminated)
        return 1;
    double t = rg_client_now();
    if (ps->file)
        write_progress(ps, t, fraction);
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

    progress_state ps = {.tty = isatty(STDERR_FILENO), .t0 = rg_client_now()};
    const char *pf = json_string_value(json_object_get(body, PROGRESS_KEY));
    const char *cf = json_string_value(json_object_get(body, CKPT_KEY));
    char progress_file[4096], ckpt_file[4096];
    snprintf(progress_file, sizeof progress_file, "%s", pf ? pf : "");
    snprintf(ckpt_file, sizeof ckpt_file, "%s", cf ? cf : "");
    double ckpt_every = json_number_value(json_object_get(body, CKPT_EVERY_KEY));
    ps.file = progress_file[0] ? progress_file : NULL;
    ps.nonce = json_incref(json_object_get(body, NONCE_KEY));
    json_object_del(body, NONCE_KEY);
    json_object_del(body, PROGRESS_KEY);
    json_object_del(body, CKPT_KEY);
    json_object_del(body, CKPT_EVERY_KEY);
    rg_params p;
    rg_error err;
    rg_error_clear(&err);
    rg_status s = rg_params_from_json(body, NULL, &p, &err);
    json_decref(body);
    if (s != RG_OK) {
        print_error_doc(rg_status_name(s), err.message, err.field, ps.nonce);
        json_decref(ps.nonce);
        return RG_EXIT_USAGE;
    }
    rg_hooks hooks = {.progress = show_progress, .ctx = &ps};
    if (ckpt_file[0] && p.kind != RG_KIND_THEORY)
        checkpoint_start(&ps, ckpt_file, ckpt_every, &p, &hooks);
    json_t *doc = NULL;
    s = rg_job_run(&p, &hooks, &doc, &err);
    /* Kept only for a run stopped by SIGTERM: that one is to be resumed. */
    if (ps.ck_on)
        rg_ckpt_end(&ps.ck, !(s == RG_ECANCELLED && terminated));
    if (ps.tty && ps.last > 0.0)
        fputs("\r\033[K", stderr);
    if (s == RG_ECANCELLED && terminated) {
        /* Not the job's end: no error document, so that the executor runs it again (from the
         * checkpoint just saved) rather than store it failed. */
        fprintf(stderr, "roughgas: stopped by SIGTERM%s\n",
                ps.stop_saved ? ", its checkpoint saved" : "");
        json_decref(ps.nonce);
        return 128 + SIGTERM;
    }
    if (s != RG_OK) {
        print_error_doc(rg_status_name(s), err.message, err.field, ps.nonce);
        json_decref(ps.nonce);
        return RG_EXIT_FAIL;
    }
    if (ps.nonce)
        json_object_set(doc, NONCE_KEY, ps.nonce);
    json_decref(ps.nonce);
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

int rg_client_version(void)
{
    json_t *engines = json_object();
    for (int k = 0; engines && k < RG_NKINDS; k++)
        json_object_set_new(engines, rg_kind_name((rg_kind)k),
                            json_string(rg_engine_version((rg_kind)k)));
    json_t *v = json_pack("{s:s,s:o}", "roughgas", RG_VERSION, "engines", engines);
    char *s = v ? json_dumps(v, JSON_COMPACT) : NULL;
    json_decref(v);
    if (s == NULL) {
        rg_client_print_error("out_of_memory", "could not write the version", "");
        return RG_EXIT_FAIL;
    }
    printf("%s\n", s);
    free(s);
    return RG_EXIT_OK;
}
