/* listing.c — the listings, for people and for scripts (their rows and flags are in main.c's
 * command table):
 *
 *   list    [filters] [--all] [--format table|json|csv]   GET /v1/jobs?…&order=newest
 *   sweeps  [filters] [--all] [--format table|json|csv]   GET /v1/sweeps?…&order=newest
 *   find    [parameters] [--format json|csv]              GET /v1/curves?… (stored curves)
 *
 * Newest first unless --oldest. Without --format: a table on a terminal, else JSON (the
 * daemon's answer). CSV has one header line and one line per row; find's CSV has one block per
 * job (a "# job ID {canonical parameters}" line, a header, the rows), blocks separated by two
 * blank lines: gnuplot's `index`. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "job.h"
#include "params.h"

/* base?name=value&… for the names whose value is not NULL (values percent-encoded). */
static int build_query(char *path, size_t size, const char *base, const char *const *names,
                       const char *const *vals, int n, const char **bad)
{
    char esc[256];
    size_t len = (size_t)snprintf(path, size, "%s", base);
    int first = 1;
    for (int k = 0; k < n; k++) {
        if (vals[k] == NULL)
            continue;
        if (rg_url_escape(vals[k], esc, sizeof esc) != 0 || len + strlen(esc) + 16 >= size) {
            *bad = names[k];
            return -1;
        }
        len += (size_t)snprintf(path + len, size - len, "%c%s=%s", first ? '?' : '&', names[k],
                                esc);
        first = 0;
    }
    return 0;
}

/* --since: YYYY-MM-DD[THH:MM[:SS]] (UTC), N followed by s, m, h or d (that long ago), or Unix
 * seconds; into out as Unix seconds. -1 when it is none of them. */
static int since_seconds(const char *v, char *out, size_t size)
{
    struct tm tm;
    memset(&tm, 0, sizeof tm);
    char *end = NULL;
    double t;
    int n = 0;
    if (sscanf(v, "%4d-%2d-%2d%n", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &n) == 3 && n == 10) {
        if (v[n] == 'T' || v[n] == ' ') {
            int m = 0;
            if (sscanf(v + n + 1, "%2d:%2d%n:%2d%n", &tm.tm_hour, &tm.tm_min, &m, &tm.tm_sec,
                       &m) < 2)
                return -1;
            n += 1 + m;
        }
        if (v[n] != '\0' || tm.tm_mon < 1 || tm.tm_mon > 12 || tm.tm_mday < 1 || tm.tm_mday > 31)
            return -1;
        tm.tm_year -= 1900;
        tm.tm_mon -= 1;
        t = (double)timegm(&tm);
    } else {
        t = strtod(v, &end);
        if (end == v || !(t >= 0) || !isfinite(t))
            return -1;
        static const char units[] = "smhd";
        static const double secs[] = {1, 60, 3600, 86400};
        const char *u = *end ? strchr(units, *end) : NULL;
        if (u && end[1] == '\0')
            t = (double)time(NULL) - t * secs[u - units];
        else if (*end)
            return -1;
    }
    snprintf(out, size, "%.0f", t > 0 ? t : 0);
    return 0;
}

/* One column of a listing: where its value is in a row, its heading, how it is shown. */
typedef enum { COL_TEXT, COL_INT, COL_REAL, COL_PERCENT, COL_TIME } col_kind;
typedef struct {
    const char *key, *sub; /* row[key], or row[key][sub] */
    const char *head;
    col_kind kind;
} column;

static const column job_columns[] = {
    {"id", NULL, "id", COL_INT},           {"kind", NULL, "kind", COL_TEXT},
    {"state", NULL, "state", COL_TEXT},    {"params", "alpha", "alpha", COL_REAL},
    {"params", "beta", "beta", COL_REAL},  {"params", "kappa", "kappa", COL_REAL},
    {"progress", NULL, "progress", COL_PERCENT}, {"user", NULL, "user", COL_TEXT},
    {"label", NULL, "label", COL_TEXT},    {"created_at", NULL, "created", COL_TIME},
    {NULL, NULL, NULL, 0},
};
static const column sweep_columns[] = {
    {"id", NULL, "id", COL_INT},         {"kind", NULL, "kind", COL_TEXT},
    {"points", NULL, "points", COL_INT}, {"user", NULL, "user", COL_TEXT},
    {"label", NULL, "label", COL_TEXT},  {"created_at", NULL, "created", COL_TIME},
    {NULL, NULL, NULL, 0},
};

/* A cell as text ("" when absent); csv: the machine's form (a fraction, Unix seconds). */
static void cell(const json_t *row, const column *col, int csv, char *buf, size_t size)
{
    const json_t *v = json_object_get(row, col->key);
    if (col->sub)
        v = json_object_get(v, col->sub);
    double x = rg_client_number(v);
    buf[0] = '\0';
    if (json_is_string(v))
        snprintf(buf, size, "%s", json_string_value(v));
    else if (isnan(x))
        return;
    else if (col->kind == COL_INT || (csv && col->kind == COL_TIME))
        snprintf(buf, size, "%.0f", x);
    else if (col->kind == COL_PERCENT && !csv)
        snprintf(buf, size, "%.0f%%", 100 * x);
    else if (col->kind == COL_TIME) {
        time_t t = (time_t)x;
        struct tm tm;
        if (gmtime_r(&t, &tm) == NULL || strftime(buf, size, "%Y-%m-%d %H:%M", &tm) == 0)
            buf[0] = '\0';
    } else
        snprintf(buf, size, "%.10g", x);
}

/* A CSV field: quoted when it holds a comma, a quote or a line break. */
static void csv_field(FILE *f, const char *s)
{
    if (strpbrk(s, ",\"\r\n") == NULL) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

#define CELL_MAX 48 /* a table's cell is cut past this (a long label); CSV keeps it whole */

static void print_rows(FILE *f, const json_t *rows, const column *cols, int csv)
{
    int ncol = 0;
    while (cols[ncol].key)
        ncol++;
    int width[16] = {0};
    char buf[1024];
    size_t i;
    const json_t *row;
    for (int k = 0; k < ncol; k++)
        width[k] = (int)strlen(cols[k].head);
    json_array_foreach(rows, i, row)
    {
        for (int k = 0; !csv && k < ncol; k++) {
            cell(row, &cols[k], 0, buf, sizeof buf);
            int w = (int)strlen(buf);
            width[k] = w > width[k] ? (w > CELL_MAX ? CELL_MAX : w) : width[k];
        }
    }
    for (int k = 0; k < ncol; k++) {
        if (csv)
            fprintf(f, "%s%s", k ? "," : "", cols[k].head);
        else
            fprintf(f, "%s%-*s", k ? "  " : "", k == ncol - 1 ? 0 : width[k], cols[k].head);
    }
    fputc('\n', f);
    json_array_foreach(rows, i, row)
    {
        for (int k = 0; k < ncol; k++) {
            cell(row, &cols[k], csv, buf, sizeof buf);
            if (csv) {
                fputs(k ? "," : "", f);
                csv_field(f, buf);
                continue;
            }
            int num = cols[k].kind != COL_TEXT && cols[k].kind != COL_TIME;
            fprintf(f, "%s%*.*s", k ? "  " : "", k == ncol - 1 ? 0 : num ? width[k] : -width[k],
                    CELL_MAX, buf[0] ? buf : "-");
        }
        fputc('\n', f);
    }
}

/* What a listing command sends and shows. */
typedef struct {
    const char *base, *array; /* "/v1/jobs", "jobs" */
    const column *cols;
} listing;

/* --format, else a table on a terminal and JSON elsewhere: 't', 'j' or 'c'. */
static char format_of(const rg_cli_args *a)
{
    const char *fmt = rg_cli_value(a, "format");
    if (fmt == NULL)
        return isatty(STDOUT_FILENO) ? 't' : 'j';
    return fmt[0];
}

/* The filters of list and sweeps as the API's query: vals[k] for names[k]. */
enum { Q_STATUS, Q_KIND, Q_LABEL, Q_USER, Q_ALPHA, Q_BETA, Q_SINCE, Q_ORDER, Q_LIMIT, Q_AFTER, NQ };
static const char *const query_names[NQ] = {"status", "kind", "label", "user", "alpha",
                                            "beta",   "since", "order", "limit", "after"};

static int query_of(const rg_cli_args *a, const char *vals[NQ], char *since, size_t size)
{
    for (int k = 0; k < NQ; k++)
        vals[k] = k == Q_ORDER ? NULL : rg_cli_value(a, query_names[k]);
    if (rg_cli_value(a, "state")) /* --state is --status */
        vals[Q_STATUS] = rg_cli_value(a, "state");
    vals[Q_ORDER] = rg_cli_given(a, "oldest") ? "oldest" : "newest";
    if (vals[Q_SINCE] && since_seconds(vals[Q_SINCE], since, size) != 0)
        return rg_cli_usage_error(a->cmd->name, "--since wants YYYY-MM-DD[THH:MM] (UTC), an age "
                                                "such as 3d, 12h or 30m, or Unix seconds",
                                  "since");
    if (vals[Q_SINCE])
        vals[Q_SINCE] = since;
    return RG_EXIT_OK;
}

static int run_listing(rg_conn *c, const rg_cli_args *a, const listing *l)
{
    const char *vals[NQ], *bad = "";
    char path[1024], cursor[32], since[32];
    int ex = query_of(a, vals, since, sizeof since);
    if (ex != RG_EXIT_OK)
        return ex;
    if (l->cols == sweep_columns)
        vals[Q_STATUS] = NULL; /* (the table has no --status for sweeps) */
    char fmt = format_of(a);
    json_t *all = json_array(), *next = json_null();
    if (all == NULL)
        return RG_EXIT_FAIL;
    for (int page = 0; page < 100000; page++) {
        if (build_query(path, sizeof path, l->base, query_names, vals, NQ, &bad) != 0) {
            ex = rg_cli_usage_error(a->cmd->name, "option value too long", bad);
            break;
        }
        json_t *j;
        ex = rg_client_call(c, "GET", path, NULL, &j);
        if (ex != RG_EXIT_OK)
            break;
        json_t *rows = json_object_get(j, l->array);
        if (!json_is_array(rows)) {
            rg_client_print_error("bad_response", "the answer has no list", l->array);
            json_decref(j);
            ex = RG_EXIT_FAIL;
            break;
        }
        json_array_extend(all, rows);
        json_decref(next);
        next = json_incref(json_object_get(j, "next"));
        int more = rg_client_id_text(next, cursor, sizeof cursor) == 0;
        json_decref(j);
        if (!more || !rg_cli_given(a, "all"))
            break;
        vals[Q_AFTER] = cursor;
    }
    if (ex == RG_EXIT_OK && fmt == 'j') {
        json_t *out = json_pack("{s:O,s:O}", l->array, all, "next", next ? next : json_null());
        char *text = out ? rg_json_dump(out) : NULL;
        if (text)
            rg_client_print_text(stdout, text, strlen(text));
        else
            ex = RG_EXIT_FAIL;
        free(text);
        json_decref(out);
    } else if (ex == RG_EXIT_OK) {
        print_rows(stdout, all, l->cols, fmt == 'c');
        if (rg_client_id_text(next, cursor, sizeof cursor) == 0)
            fprintf(stderr, "roughgas: more %s: --after %s for the next page, or --all\n",
                    l->array, cursor);
    }
    json_decref(next);
    json_decref(all);
    return ex;
}

int rg_cmd_list(rg_conn *c, const rg_cli_args *a)
{
    static const listing l = {"/v1/jobs", "jobs", job_columns};
    return run_listing(c, a, &l);
}

int rg_cmd_sweeps(rg_conn *c, const rg_cli_args *a)
{
    static const listing l = {"/v1/sweeps", "sweeps", sweep_columns};
    return run_listing(c, a, &l);
}

/* find's CSV: per job, "# job ID {canonical parameters}", then core's CSV of its curves (the
 * same text as GET /v1/jobs/ID/curves?format=csv), blocks two blank lines apart. */
static int print_curves_csv(const json_t *answer)
{
    const json_t *list = json_object_get(answer, "curves"), *e;
    if (!json_is_array(list)) {
        rg_client_print_error("bad_response", "the answer has no \"curves\" list", "curves");
        return RG_EXIT_FAIL;
    }
    rg_limits lim;
    rg_limits_default(&lim);
    size_t i;
    json_array_foreach(list, i, e)
    {
        rg_params p;
        rg_error err;
        rg_error_clear(&err);
        char *canon = NULL, *csv = rg_curves_csv(json_object_get(e, "curves"), NULL);
        if (rg_params_from_json(json_object_get(e, "params"), &lim, &p, &err) == RG_OK)
            canon = rg_params_canonical(&p);
        if (csv == NULL || canon == NULL) {
            free(csv);
            free(canon);
            rg_client_print_error("bad_response", "a job of the answer has no curves or "
                                                  "parameters the client can read", "curves");
            return RG_EXIT_FAIL;
        }
        printf("%s# job %.0f %s\n%s", i ? "\n\n" : "", rg_client_number(json_object_get(e, "job")),
               canon, csv);
        free(csv);
        free(canon);
    }
    return RG_EXIT_OK;
}

/* GET /v1/curves: the stored curves of succeeded jobs with these parameters. */
int rg_cmd_find(rg_conn *c, const rg_cli_args *a)
{
    static const char *const names[] = {"kind", "alpha", "beta",  "kappa",
                                        "quantity", "limit", "after"};
    enum { N = sizeof names / sizeof *names };
    const char *vals[N];
    for (int k = 0; k < N; k++)
        vals[k] = rg_cli_value(a, names[k]);
    char path[1024], cursor[32];
    const char *bad = "";
    if (build_query(path, sizeof path, "/v1/curves", names, vals, N, &bad) != 0)
        return rg_cli_usage_error(a->cmd->name, "option value too long", bad);
    const char *fmt = rg_cli_value(a, "format");
    if (fmt == NULL || strcmp(fmt, "csv") != 0)
        return rg_client_request_print(c, "GET", path);
    json_t *j;
    int ex = rg_client_call(c, "GET", path, NULL, &j);
    if (ex != RG_EXIT_OK)
        return ex;
    ex = print_curves_csv(j);
    if (ex == RG_EXIT_OK && rg_client_id_text(json_object_get(j, "next"), cursor,
                                              sizeof cursor) == 0)
        fprintf(stderr, "roughgas: more jobs: --after %s for the next page\n", cursor);
    json_decref(j);
    return ex;
}
