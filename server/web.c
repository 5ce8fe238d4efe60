/* web.c — the web page of roughgasd (see web.h).
 *
 * Every page is the template server/web/index.html with its title and its main part filled in
 * here, from the store, as plain HTML tables: a browser without JavaScript reads the jobs, a
 * job's stationary values and a sweep's points, and follows the links to the CSV and JSON behind
 * them. server/web/app.js then enhances the page over the JSON API (filters without a reload,
 * live progress, the charts, the submit form). Everything that comes from the store or the
 * request is HTML-escaped. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "buf.h"
#include "jobstate.h"
#include "params.h"
#include "quantity.h"
#include "web.h"

#define WEB_MAX_PAGE ((size_t)16 << 20) /* an HTML page is capped at 16 MiB */
#define WEB_ROWS 200                    /* job rows on one page of the list */
#define WEB_SWEEPS 50                   /* sweeps listed on the front page */
#define WEB_SCAN_PAGE 1000              /* jobs read from the store at a time while filtering */

/* ---- HTML text ---- */

static void raw(rg_buf *b, const char *s)
{
    rg_buf_add(b, s, strlen(s));
}

/* s with &, <, >, " and ' escaped: safe in element text and in quoted attributes. */
static void esc(rg_buf *b, const char *s)
{
    const char *run = s;
    for (; s && *s; s++) {
        const char *rep = NULL;
        switch (*s) {
        case '&': rep = "&amp;"; break;
        case '<': rep = "&lt;"; break;
        case '>': rep = "&gt;"; break;
        case '"': rep = "&quot;"; break;
        case '\'': rep = "&#39;"; break;
        default: continue;
        }
        rg_buf_add(b, run, (size_t)(s - run));
        raw(b, rep);
        run = s + 1;
    }
    if (run)
        rg_buf_add(b, run, strlen(run));
}

/* A number as a person reads it (6 significant digits), "—" for null or a non-number. */
static void num(rg_buf *b, const json_t *v)
{
    if (json_is_integer(v))
        rg_buf_printf(b, "%lld", (long long)json_integer_value(v));
    else if (json_is_real(v))
        rg_buf_printf(b, "%.6g", json_real_value(v));
    else
        raw(b, "—");
}

/* A JSON value in a cell: numbers as num(), strings escaped, anything else as compact JSON. */
static void value(rg_buf *b, const json_t *v)
{
    if (json_is_number(v) || v == NULL || json_is_null(v)) {
        num(b, v);
    } else if (json_is_string(v)) {
        esc(b, json_string_value(v));
    } else {
        char *t = json_dumps(v, JSON_COMPACT | JSON_ENCODE_ANY | JSON_REAL_PRECISION(12));
        esc(b, t ? t : "?");
        free(t);
    }
}

/* Unix seconds as UTC "YYYY-MM-DD HH:MM:SS", "—" for null. */
static void when(rg_buf *b, const json_t *v)
{
    if (!json_is_number(v)) {
        raw(b, "—");
        return;
    }
    time_t t = (time_t)json_number_value(v);
    struct tm tm;
    char s[32];
    if (gmtime_r(&t, &tm) && strftime(s, sizeof s, "%Y-%m-%d %H:%M:%S", &tm))
        raw(b, s);
    else
        raw(b, "—");
}

/* The job's label when the API gives one (at the top or among the parameters), else NULL. */
static const char *job_label(const json_t *job)
{
    const json_t *l = json_object_get(job, "label");
    if (!json_is_string(l))
        l = json_object_get(json_object_get(job, "params"), "label");
    return json_is_string(l) ? json_string_value(l) : NULL;
}

/* The state of a job with its progress bar and ETA while it runs. */
static void state_cell(rg_buf *b, const json_t *job)
{
    const char *state = json_string_value(json_object_get(job, "state"));
    state = state ? state : "?";
    raw(b, "<td class=\"state s-");
    esc(b, state);
    raw(b, "\">");
    esc(b, state);
    if (rg_job_state_from_name(state) == RG_JOB_RUNNING) {
        double p = json_number_value(json_object_get(job, "progress"));
        const json_t *eta = json_object_get(job, "eta_seconds");
        rg_buf_printf(b, " <progress max=\"1\" value=\"%.4f\"></progress> %.0f %%", p, 100 * p);
        if (json_is_number(eta))
            rg_buf_printf(b, ", ETA %.0f s", json_number_value(eta));
    }
    const json_t *err = json_object_get(job, "error");
    if (json_is_object(err)) {
        raw(b, " <span class=\"err\">");
        esc(b, json_string_value(json_object_get(err, "code")));
        raw(b, "</span>");
    }
    raw(b, "</td>");
}

/* One row of the job table; app.js draws the same row from GET /v1/jobs (jobRow). */
static void job_row(rg_buf *b, const json_t *job)
{
    long long id = (long long)json_integer_value(json_object_get(job, "id"));
    const json_t *p = json_object_get(job, "params");
    const char *kind = json_string_value(json_object_get(job, "kind"));
    const char *state = json_string_value(json_object_get(job, "state"));
    rg_buf_printf(b, "<tr data-id=\"%lld\" data-state=\"", id);
    esc(b, state ? state : "");
    rg_buf_printf(b, "\"><td><a href=\"/jobs/%lld\">%lld</a></td><td>", id, id);
    esc(b, kind ? kind : "?");
    raw(b, "</td>");
    state_cell(b, job);
    static const char *const cols[] = {"alpha", "beta", "kappa", "collisions", "particles"};
    for (size_t i = 0; i < sizeof cols / sizeof cols[0]; i++) {
        raw(b, "<td class=\"num\">");
        num(b, json_object_get(p, cols[i]));
        raw(b, "</td>");
    }
    raw(b, "<td>");
    const char *label = job_label(job);
    esc(b, label ? label : "");
    raw(b, "</td><td>");
    when(b, json_object_get(job, "created_at"));
    rg_buf_printf(b, "</td><td class=\"links\"><a href=\"/v1/jobs/%lld\">JSON</a>", id);
    if (state && rg_job_state_from_name(state) == RG_JOB_SUCCEEDED)
        rg_buf_printf(b, " <a href=\"/v1/jobs/%lld/result\">result</a> <a "
                         "href=\"/v1/jobs/%lld/curves?format=csv\">CSV</a>", id, id);
    raw(b, "</td></tr>\n");
}

/* ---- the template ---- */

static const struct rg_web_file *web_file(const char *name)
{
    for (const struct rg_web_file *f = rg_web_files; f->name; f++)
        if (strcmp(f->name, name) == 0)
            return f;
    return NULL;
}

/* The whole page: index.html with its two marks replaced by title (escaped) and main (HTML). */
static char *page(const char *title, rg_buf *main_part)
{
    const struct rg_web_file *t = web_file("index.html");
    char *mainhtml = rg_buf_take(main_part);
    if (t == NULL || mainhtml == NULL) {
        free(mainhtml);
        return NULL;
    }
    const char *tpl = (const char *)t->data;
    const char *mt = strstr(tpl, "<!--rg:title-->"), *mm = strstr(tpl, "<!--rg:main-->");
    rg_buf b;
    rg_buf_init(&b, WEB_MAX_PAGE);
    if (mt && mm && mt < mm) {
        rg_buf_add(&b, tpl, (size_t)(mt - tpl));
        esc(&b, title);
        const char *after_t = mt + strlen("<!--rg:title-->");
        rg_buf_add(&b, after_t, (size_t)(mm - after_t));
        raw(&b, mainhtml);
        raw(&b, mm + strlen("<!--rg:main-->"));
    } else { /* a template without its marks is a build mistake: say so in the page */
        raw(&b, "<!DOCTYPE html><p>roughgasd: the page template has no marks</p>");
    }
    free(mainhtml);
    return rg_buf_take(&b);
}

/* ---- the views ---- */

static const char *arg(struct MHD_Connection *c, const char *name)
{
    const char *v = c ? MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, name) : NULL;
    return v && *v ? v : NULL;
}

/* A finite number from a filter field: 0 ok (absent: NaN), -1 not a number. */
static int real_filter(const char *s, double *x)
{
    *x = NAN;
    if (s == NULL)
        return 0;
    char *end;
    double d = strtod(s, &end);
    if (end == s || *end || !isfinite(d))
        return -1;
    *x = d;
    return 0;
}

/* A select of the filter form: "any" and the n names, the one chosen selected. */
static void select_field(rg_buf *b, const char *name, const char *label, int n,
                         const char *(*name_of)(int), const char *chosen)
{
    rg_buf_printf(b, "<label>%s <select name=\"%s\" id=\"filter-%s\"><option value=\"\">any</option>",
                  label, name, name);
    for (int i = 0; i < n; i++) {
        raw(b, "<option");
        if (chosen && strcmp(chosen, name_of(i)) == 0)
            raw(b, " selected");
        raw(b, ">");
        esc(b, name_of(i));
        raw(b, "</option>");
    }
    raw(b, "</select></label>\n");
}

static const char *kind_name_of(int i)
{
    return rg_kind_name((rg_kind)i);
}

static const char *state_name_of(int i)
{
    return rg_job_state_name((rg_job_state)i);
}

static void text_filter(rg_buf *b, const char *name, const char *label, const char *v)
{
    rg_buf_printf(b, "<label>%s <input name=\"%s\" id=\"filter-%s\" size=\"6\" value=\"", label,
                  name, name);
    esc(b, v ? v : "");
    raw(b, "\"></label>\n");
}

/* The submit form, one field per row of the parameter table (params.c), each with its place for
 * the daemon's error naming that field. app.js sends it as JSON; without JavaScript it says so. */
static void submit_form(rg_buf *b)
{
    raw(b, "<section id=\"submit\"><h2>Submit a job or a sweep</h2>\n"
           "<form id=\"submit-form\" novalidate>\n<p class=\"what\">"
           "<label><input type=\"radio\" name=\"what\" value=\"job\" checked> a job</label> "
           "<label><input type=\"radio\" name=\"what\" value=\"sweep\"> a sweep: α and/or β as "
           "a list <code>0.7, 0.9</code> or a range <code>from:to:step</code></label></p>\n"
           "<div class=\"fields\">\n");
    int n;
    const rg_param_info *t = rg_param_table(&n);
    for (int i = 0; i < n; i++) {
        const rg_param_info *d = &t[i];
        raw(b, "<div class=\"field\" data-field=\"");
        esc(b, d->name);
        raw(b, "\" data-kinds=\"");
        for (int k = 0; k < RG_NKINDS; k++)
            if (rg_param_accepts(d, (rg_kind)k))
                rg_buf_printf(b, "%s ", rg_kind_name((rg_kind)k));
        raw(b, "\"");
        /* The default of each kind, shown as the placeholder (app.js switches it with the kind). */
        if (!d->required && d->type != RG_PT_CHOICE)
            for (int k = 0; k < RG_NKINDS; k++) {
                double def = rg_param_default(d, (rg_kind)k);
                rg_buf_printf(b, " data-def-%s=\"", rg_kind_name((rg_kind)k));
                if (d->type == RG_PT_REAL_OR_AUTO && def < 0)
                    raw(b, "auto");
                else if (strcmp(d->name, "max_seconds") == 0 && def == 0)
                    raw(b, "the daemon's");
                else if (strcmp(d->name, "threads") == 0 && def == 0)
                    raw(b, "one per core");
                else
                    rg_buf_printf(b, "%.15g", def);
                raw(b, "\"");
            }
        raw(b, "><label for=\"f-");
        esc(b, d->name);
        raw(b, "\">");
        esc(b, d->name);
        raw(b, "</label> ");
        if (d->ctype == RG_PC_KIND) {
            raw(b, "<select id=\"f-kind\" name=\"kind\">");
            for (int k = 0; k < RG_NKINDS; k++) {
                raw(b, "<option>");
                esc(b, rg_kind_name((rg_kind)k));
                raw(b, "</option>");
            }
            raw(b, "</select>");
        } else if (d->ctype == RG_PC_SPACING) {
            raw(b, "<select id=\"f-spacing\" name=\"spacing\"><option value=\"\">default "
                   "(log)</option><option>log</option><option>linear</option></select>");
        } else {
            raw(b, "<input id=\"f-");
            esc(b, d->name);
            raw(b, "\" name=\"");
            esc(b, d->name);
            raw(b, d->required ? "\" placeholder=\"required\">" : "\">");
        }
        raw(b, " <span class=\"hint\">");
        /* the table's meaning of kind names its source file; a person wants the engines */
        esc(b, d->ctype == RG_PC_KIND ? "Grad–Sonine theory, DSMC or event-driven MD" : d->meaning);
        raw(b, "</span> <span class=\"field-error\" role=\"alert\" id=\"err-");
        esc(b, d->name);
        raw(b, "\"></span></div>\n");
    }
    raw(b, "</div>\n<p><button type=\"submit\" id=\"submit-button\">Submit</button> "
           "<span id=\"submit-status\" role=\"status\"></span> "
           "<span class=\"field-error\" id=\"err-body\" role=\"alert\"></span></p>\n</form>\n"
           "<noscript><p>Submitting from this page needs JavaScript; without it: <code>curl -X "
           "POST -H 'Content-Type: application/json' URL/v1/jobs -d "
           "'{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0}'</code> (docs/API.md)</p></noscript>\n"
           "</section>\n");
}

/* The sweeps, newest first. */
static void sweep_list(rg_buf *b, sqlite3 *db)
{
    json_t *o;
    raw(b, "<section id=\"sweeps\"><h2>Sweeps</h2>\n");
    if (rg_store_recent_sweeps(db, WEB_SWEEPS, &o) != RG_OK) {
        raw(b, "<p class=\"err\">the database could not list the sweeps</p></section>\n");
        return;
    }
    json_t *list = json_object_get(o, "sweeps");
    if (json_array_size(list) == 0) {
        raw(b, "<p>No sweep yet.</p></section>\n");
        json_decref(o);
        return;
    }
    raw(b, "<table class=\"list\" id=\"sweep-table\"><thead><tr><th>sweep</th><th>kind</th>"
           "<th>points</th><th>α</th><th>β</th><th>created (UTC)</th><th>data</th></tr></thead>"
           "<tbody>\n");
    size_t i;
    json_t *s;
    json_array_foreach(list, i, s) {
        long long id = (long long)json_integer_value(json_object_get(s, "id"));
        json_t *req = json_object_get(s, "request");
        rg_buf_printf(b, "<tr data-id=\"%lld\"><td><a href=\"/sweeps/%lld\">%lld</a></td><td>", id,
                      id, id);
        esc(b, json_string_value(json_object_get(s, "kind")));
        raw(b, "</td><td class=\"num\">");
        num(b, json_object_get(s, "points_total"));
        raw(b, "</td><td>");
        value(b, json_object_get(req, "alpha"));
        raw(b, "</td><td>");
        value(b, json_object_get(req, "beta"));
        raw(b, "</td><td>");
        when(b, json_object_get(s, "created_at"));
        rg_buf_printf(b, "</td><td class=\"links\"><a href=\"/v1/sweeps/%lld\">JSON</a> <a "
                         "href=\"/v1/sweeps/%lld?format=csv\">CSV</a></td></tr>\n", id, id);
    }
    raw(b, "</tbody></table></section>\n");
    json_decref(o);
}

/* `/`: the filters, the jobs that pass them (WEB_ROWS at a time from ?after=), the sweeps, the
 * form. kind and status are filtered by the store, α, β and the label here. Returns the status. */
static int view_index(struct MHD_Connection *c, sqlite3 *db, rg_buf *b)
{
    const char *kind = arg(c, "kind"), *status = arg(c, "status"), *label = arg(c, "label");
    const char *alpha_s = arg(c, "alpha"), *beta_s = arg(c, "beta"), *after_s = arg(c, "after");
    double alpha = NAN, beta = NAN; /* (a bad kind leaves them unparsed) */
    char bad[160] = "";
    if (kind && rg_kind_from_name(kind) < 0)
        snprintf(bad, sizeof bad, "kind is not one of the kinds");
    else if (status && rg_job_state_from_name(status) < 0)
        snprintf(bad, sizeof bad, "status is not one of the states");
    else if (real_filter(alpha_s, &alpha))
        snprintf(bad, sizeof bad, "α must be a number");
    else if (real_filter(beta_s, &beta))
        snprintf(bad, sizeof bad, "β must be a number");
    long long after = after_s ? atoll(after_s) : 0;
    if (after < 0)
        after = 0;

    raw(b, "<section id=\"view\" data-view=\"index\">\n<h1>Jobs</h1>\n"
           "<form id=\"filters\" method=\"get\" action=\"/\">\n");
    select_field(b, "kind", "kind", RG_NKINDS, kind_name_of, kind);
    select_field(b, "status", "state", RG_NJOBSTATES, state_name_of, status);
    text_filter(b, "alpha", "α", alpha_s);
    text_filter(b, "beta", "β", beta_s);
    text_filter(b, "label", "label", label);
    raw(b, "<button type=\"submit\">Filter</button> <a href=\"/\">all jobs</a> "
           "<span id=\"list-status\" role=\"status\"></span></form>\n");
    if (bad[0]) {
        raw(b, "<p class=\"err\" id=\"filter-error\">");
        esc(b, bad);
        raw(b, "</p></section>\n");
        return 400;
    }
    raw(b, "<div class=\"table-scroll\"><table class=\"list\" id=\"job-table\"><thead><tr><th>job</th><th>kind</th>"
           "<th>state</th><th>α</th><th>β</th><th>κ</th><th>N<sub>max</sub></th>"
           "<th>particles</th><th>label</th><th>created (UTC)</th><th>data</th></tr></thead>"
           "<tbody>\n");
    int shown = 0;
    long long next = 0, cursor = after;
    for (;;) {
        json_t *o;
        /* α and β go to the store (indexed, 009): the page does not scan the store for them */
        rg_job_filter f = {status, kind, NULL, NULL, alpha, beta};
        if (rg_store_list_jobs(db, &f, WEB_SCAN_PAGE, cursor, &o) != RG_OK) {
            raw(b, "</tbody></table></div><p class=\"err\">the database could not list the jobs</p>"
                   "</section>\n");
            return 503;
        }
        size_t i;
        json_t *job;
        json_array_foreach(json_object_get(o, "jobs"), i, job) {
            cursor = (long long)json_integer_value(json_object_get(job, "id"));
            const char *l = job_label(job);
            if (label && (l == NULL || strstr(l, label) == NULL))
                continue;
            if (shown == WEB_ROWS) {
                next = cursor - 1; /* this row starts the next page */
                break;
            }
            job_row(b, job);
            shown++;
        }
        int more = json_is_integer(json_object_get(o, "next"));
        json_decref(o);
        if (next || !more)
            break;
    }
    raw(b, "</tbody></table></div>\n");
    rg_buf_printf(b, "<p id=\"job-count\"><span id=\"job-count-n\">%d job%s shown</span>", shown,
                  shown == 1 ? "" : "s");
    if (next) {
        raw(b, "; <a id=\"next-page\" href=\"/?");
        static const char *const keep[] = {"kind", "status", "alpha", "beta", "label"};
        for (size_t k = 0; k < sizeof keep / sizeof keep[0]; k++) {
            const char *v = arg(c, keep[k]);
            if (v == NULL)
                continue;
            /* the value goes back into a URL: percent-encode what is not plain */
            rg_buf_printf(b, "%s=", keep[k]);
            for (const unsigned char *u = (const unsigned char *)v; *u; u++) {
                if ((*u >= 'a' && *u <= 'z') || (*u >= 'A' && *u <= 'Z') ||
                    (*u >= '0' && *u <= '9') || *u == '.' || *u == '-' || *u == '_')
                    rg_buf_add(b, u, 1);
                else
                    rg_buf_printf(b, "%%%02X", *u);
            }
            raw(b, "&amp;");
        }
        rg_buf_printf(b, "after=%lld\">next %d</a>", next, WEB_ROWS);
    }
    raw(b, ". JSON: <a href=\"/v1/jobs\">/v1/jobs</a></p>\n</section>\n");
    sweep_list(b, db);
    submit_form(b);
    return 200;
}

/* A two-column table of an object's members. */
static void kv_table(rg_buf *b, const char *id, const json_t *o)
{
    rg_buf_printf(b, "<table class=\"kv\" id=\"%s\"><tbody>\n", id);
    const char *k;
    json_t *v;
    json_object_foreach((json_t *)o, k, v) {
        raw(b, "<tr><th>");
        esc(b, k);
        raw(b, "</th><td>");
        value(b, v);
        raw(b, "</td></tr>\n");
    }
    raw(b, "</tbody></table>\n");
}

/* The state's stationary values (with their errors and N_r where the document has them), from
 * the quantity table, and the document's other figures. */
static void result_tables(rg_buf *b, const json_t *doc)
{
    const json_t *st = json_object_get(doc, "stationary"), *se = json_object_get(doc, "stationary_se");
    const json_t *nr = json_object_get(json_object_get(doc, "relaxation"), "N_r");
    raw(b, "<h2>Stationary values</h2>\n<table class=\"list\" id=\"stationary\"><thead><tr>"
           "<th>quantity</th><th></th><th>value</th><th>standard error</th><th>N<sub>r</sub>"
           "</th><th>meaning</th></tr></thead><tbody>\n");
    for (int q = 0; q < RG_NSTATE; q++) {
        const char *name = rg_quantities[q].name;
        raw(b, "<tr data-quantity=\"");
        esc(b, name);
        raw(b, "\"><td>");
        esc(b, rg_quantities[q].symbol);
        raw(b, "</td><td><code>");
        esc(b, name);
        raw(b, "</code></td><td class=\"num\">");
        num(b, json_object_get(st, name));
        raw(b, "</td><td class=\"num\">");
        num(b, json_object_get(se, name));
        raw(b, "</td><td class=\"num\">");
        num(b, json_object_get(nr, name));
        raw(b, "</td><td>");
        esc(b, rg_quantities[q].meaning);
        raw(b, "</td></tr>\n");
    }
    raw(b, "</tbody></table>\n");
    static const char *const figures[] = {"theta_maxwell", "collisions", "wall_seconds",
                                          "collisions_per_second"};
    json_t *o = json_object();
    if (o == NULL)
        return;
    for (size_t i = 0; i < sizeof figures / sizeof figures[0]; i++) {
        json_t *v = json_object_get(doc, figures[i]);
        if (v)
            json_object_set(o, figures[i], v);
    }
    json_t *rel = json_object_get(doc, "relaxation"), *v;
    if ((v = json_object_get(rel, "tau_slowest")))
        json_object_set(o, "relaxation tau_slowest", v);
    if ((v = json_object_get(nr, "max")))
        json_object_set(o, "N_r max", v);
    if ((v = json_object_get(doc, "average_window")))
        json_object_set(o, "average_window", v);
    if ((v = json_object_get(doc, "note")))
        json_object_set(o, "note", v);
    if (json_object_size(o)) {
        raw(b, "<h2>Figures of the run</h2>\n");
        kv_table(b, "figures", o);
    }
    json_decref(o);
}

static int not_found(rg_buf *b, const char *what, long long id)
{
    rg_buf_printf(b, "<section id=\"view\" data-view=\"none\"><h1>No %s %lld</h1><p><a "
                     "href=\"/\">All jobs</a></p></section>\n", what, id);
    return 404;
}

/* `/jobs/{id}`. */
static int view_job(sqlite3 *db, long long id, rg_buf *b, char *title, size_t tsize)
{
    json_t *job;
    rg_status rc = rg_store_job_json(db, id, &job);
    if (rc == RG_ENOTFOUND)
        return not_found(b, "job", id);
    if (rc != RG_OK) {
        raw(b, "<p class=\"err\">the database could not answer; try again</p>");
        return 503;
    }
    const char *kind = json_string_value(json_object_get(job, "kind"));
    const char *state = json_string_value(json_object_get(job, "state"));
    const json_t *p = json_object_get(job, "params");
    snprintf(title, tsize, "Job %lld: %s, α = %.6g, β = %.6g", id, kind ? kind : "?",
             json_number_value(json_object_get(p, "alpha")),
             json_number_value(json_object_get(p, "beta")));
    rg_buf_printf(b, "<section id=\"view\" data-view=\"job\" data-id=\"%lld\" data-kind=\"", id);
    esc(b, kind ? kind : "");
    raw(b, "\" data-state=\"");
    esc(b, state ? state : "");
    raw(b, "\">\n<h1>");
    esc(b, title);
    raw(b, "</h1>\n<table class=\"kv\" id=\"job-state\"><tbody><tr><th>state</th>");
    state_cell(b, job);
    raw(b, "</tr>\n");
    static const char *const fields[] = {"engine_version", "attempts", "max_seconds"};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        raw(b, "<tr><th>");
        esc(b, fields[i]);
        raw(b, "</th><td>");
        value(b, json_object_get(job, fields[i]));
        raw(b, "</td></tr>\n");
    }
    static const char *const times[] = {"created_at", "started_at", "finished_at"};
    for (size_t i = 0; i < sizeof times / sizeof times[0]; i++) {
        raw(b, "<tr><th>");
        esc(b, times[i]);
        raw(b, " (UTC)</th><td>");
        when(b, json_object_get(job, times[i]));
        raw(b, "</td></tr>\n");
    }
    const json_t *err = json_object_get(job, "error");
    if (json_is_object(err)) {
        raw(b, "<tr><th>error</th><td class=\"err\">");
        esc(b, json_string_value(json_object_get(err, "code")));
        raw(b, ": ");
        esc(b, json_string_value(json_object_get(err, "message")));
        raw(b, "</td></tr>\n");
    }
    raw(b, "</tbody></table>\n");
    rg_buf_printf(b, "<p class=\"links\" id=\"job-links\">Data: <a href=\"/v1/jobs/%lld\">job "
                     "(JSON)</a>", id);
    int done = state && rg_job_state_from_name(state) == RG_JOB_SUCCEEDED;
    if (done)
        rg_buf_printf(b, " · <a href=\"/v1/jobs/%lld/result\">result document (JSON)</a> · <a "
                         "href=\"/v1/jobs/%lld/curves?format=csv\">curves (CSV)</a> · <a "
                         "href=\"/v1/jobs/%lld/curves\">curves (JSON)</a> · <a "
                         "href=\"/v1/jobs/%lld/distributions\">distributions (JSON)</a>",
                      id, id, id, id);
    raw(b, "</p>\n");
    if (done) {
        char *text = NULL;
        rg_job_state st;
        json_t *doc = NULL;
        if (rg_store_result_text(db, id, &text, &st) == RG_OK)
            doc = json_loads(text, 0, NULL);
        free(text);
        if (doc)
            result_tables(b, doc);
        else
            raw(b, "<p class=\"err\">the stored result could not be read</p>\n");
        json_decref(doc);
        raw(b, "<h2>Curves</h2>\n<div id=\"curve-charts\" class=\"charts\"><noscript>The charts "
               "need JavaScript; the CSV above has the numbers.</noscript></div>\n"
               "<h2>Distributions</h2>\n<div id=\"dist-charts\" class=\"charts\"><noscript>The charts "
               "need JavaScript; the distributions (JSON) above have the numbers.</noscript></div>\n");
    }
    raw(b, "<h2>Parameters</h2>\n");
    kv_table(b, "params", p);
    raw(b, "</section>\n");
    json_decref(job);
    return 200;
}

/* `/sweeps/{id}`. */
static int view_sweep(rg_server *srv, sqlite3 *db, long long id, rg_buf *b, char *title,
                      size_t tsize)
{
    json_t *o;
    rg_status rc = rg_store_sweep_json(db, id, srv->n_workers, &o);
    if (rc == RG_ENOTFOUND)
        return not_found(b, "sweep", id);
    if (rc != RG_OK) {
        raw(b, "<p class=\"err\">the database could not answer; try again</p>");
        return 503;
    }
    const char *kind = json_string_value(json_object_get(o, "kind"));
    const char *state = json_string_value(json_object_get(o, "state"));
    snprintf(title, tsize, "Sweep %lld: %s, %lld points", id, kind ? kind : "?",
             (long long)json_integer_value(json_object_get(o, "points_total")));
    rg_buf_printf(b, "<section id=\"view\" data-view=\"sweep\" data-id=\"%lld\" data-kind=\"", id);
    esc(b, kind ? kind : "");
    raw(b, "\" data-state=\"");
    esc(b, state ? state : "");
    raw(b, "\">\n<h1>");
    esc(b, title);
    raw(b, "</h1>\n<table class=\"kv\" id=\"sweep-state\"><tbody><tr><th>state</th><td id=\"sweep-progress\">");
    esc(b, state ? state : "?");
    rg_buf_printf(b, " <progress max=\"1\" value=\"%.4f\"></progress> %lld of %lld done, %lld "
                     "failed",
                  json_number_value(json_object_get(o, "progress")),
                  (long long)json_integer_value(json_object_get(o, "done")),
                  (long long)json_integer_value(json_object_get(o, "points_total")),
                  (long long)json_integer_value(json_object_get(o, "failed")));
    raw(b, "</td></tr>\n<tr><th>request</th><td><code>");
    value(b, json_object_get(o, "request"));
    raw(b, "</code></td></tr>\n<tr><th>created (UTC)</th><td>");
    when(b, json_object_get(o, "created_at"));
    rg_buf_printf(b, "</td></tr></tbody></table>\n<p class=\"links\">Data: <a "
                     "href=\"/v1/sweeps/%lld\">sweep (JSON)</a> · <a "
                     "href=\"/v1/sweeps/%lld?format=csv\">stationary values (CSV)</a></p>\n"
                     "<h2>Stationary values vs β</h2>\n<div id=\"sweep-charts\" class=\"charts\">"
                     "<noscript>The charts need JavaScript; the table below and the CSV have the "
                     "numbers.</noscript></div>\n<h2>Points</h2>\n"
                     "<table class=\"list\" id=\"point-table\"><thead><tr><th>α</th><th>β</th>"
                     "<th>job</th><th>state</th>", id, id);
    for (int q = 0; q < RG_NSTATE; q++) {
        raw(b, "<th>");
        esc(b, rg_quantities[q].symbol);
        raw(b, "</th>");
    }
    raw(b, "</tr></thead><tbody>\n");
    size_t i;
    json_t *pt;
    json_array_foreach(json_object_get(o, "points"), i, pt) {
        long long job = (long long)json_integer_value(json_object_get(pt, "job"));
        const char *ps = json_string_value(json_object_get(pt, "state"));
        raw(b, "<tr><td class=\"num\">");
        num(b, json_object_get(pt, "alpha"));
        raw(b, "</td><td class=\"num\">");
        num(b, json_object_get(pt, "beta"));
        rg_buf_printf(b, "</td><td><a href=\"/jobs/%lld\">%lld</a></td><td class=\"state s-", job,
                      job);
        esc(b, ps ? ps : "");
        raw(b, "\">");
        esc(b, ps ? ps : "?");
        raw(b, "</td>");
        const json_t *st = json_object_get(pt, "stationary"), *se = json_object_get(pt, "stationary_se");
        for (int q = 0; q < RG_NSTATE; q++) {
            raw(b, "<td class=\"num\">");
            num(b, json_object_get(st, rg_quantities[q].name));
            const json_t *e = json_object_get(se, rg_quantities[q].name);
            if (json_is_number(e)) {
                raw(b, " ± ");
                num(b, e);
            }
            raw(b, "</td>");
        }
        raw(b, "</tr>\n");
    }
    raw(b, "</tbody></table>\n</section>\n");
    json_decref(o);
    return 200;
}

/* The state's quantities (name, symbol, meaning) from the quantity table, for app.js's charts. */
static void quantities_json(rg_buf *b)
{
    json_t *a = json_array();
    for (int q = 0; a && q < RG_NSTATE; q++)
        json_array_append_new(a, json_pack("{s:s,s:s,s:s}", "name", rg_quantities[q].name,
                                           "symbol", rg_quantities[q].symbol, "meaning",
                                           rg_quantities[q].meaning));
    /* JSON_ESCAPE_SLASH: no "</script>" can end the element early */
    char *t = a ? json_dumps(a, JSON_COMPACT | JSON_ESCAPE_SLASH) : NULL;
    json_decref(a);
    raw(b, "<script type=\"application/json\" id=\"rg-quantities\">");
    raw(b, t ? t : "[]");
    raw(b, "</script>\n");
    free(t);
}

/* ---- routing ---- */

static const char *content_type(const char *name)
{
    const char *dot = strrchr(name, '.');
    if (dot && strcmp(dot, ".js") == 0)
        return "text/javascript; charset=utf-8";
    if (dot && strcmp(dot, ".css") == 0)
        return "text/css; charset=utf-8";
    return "application/octet-stream";
}

/* The id after prefix in url ("/jobs/12"), 0 when url is not prefix + a decimal id. */
static long long id_after(const char *url, const char *prefix)
{
    size_t n = strlen(prefix);
    if (strncmp(url, prefix, n) != 0)
        return 0;
    const char *s = url + n;
    size_t len = strlen(s);
    if (len == 0 || len > 18 || strspn(s, "0123456789") != len)
        return 0;
    return atoll(s);
}

/* The page of a request that may not read the store: its view and id, no data (not even whether
 * the id exists); app.js asks for the token and loads the page again with it. */
static int view_shell(rg_buf *b, const char *view, long long id)
{
    rg_buf_printf(b, "<section id=\"view\" data-view=\"%s\" data-id=\"%lld\" data-restricted=\"1\">"
                     "\n<p id=\"restricted-note\">This daemon has accounts: the page shows its "
                     "tables once it has your token (<code>roughgasd user token NAME</code> prints "
                     "one).</p>\n<noscript><p>Without JavaScript the page cannot send a token: "
                     "use the API with <code>curl -H 'Authorization: Bearer TOKEN'</code> "
                     "(docs/API.md).</p></noscript>\n</section>\n", view, id);
    return 200;
}

int rg_web_route(rg_server *srv, struct MHD_Connection *c, const char *url, const char *method,
                 int may_read, int *status, char **body, const char **ctype)
{
    if (strcmp(method, "GET") != 0 && strcmp(method, "HEAD") != 0)
        return 0;
    if (strncmp(url, "/static/", 8) == 0) {
        const struct rg_web_file *f = web_file(url + 8);
        if (f == NULL || strcmp(f->name, "index.html") == 0) /* the template is no page */
            return 0;
        char *copy = malloc(f->len + 1);
        if (copy)
            memcpy(copy, f->data, f->len + 1);
        *status = copy ? 200 : 503;
        *body = copy ? copy : strdup("out of memory");
        *ctype = copy ? content_type(f->name) : "text/plain; charset=utf-8";
        return 1;
    }
    int index = strcmp(url, "/") == 0 || strcmp(url, "/index.html") == 0;
    long long job = id_after(url, "/jobs/"), sweep = id_after(url, "/sweeps/");
    if (!index && job <= 0 && sweep <= 0)
        return 0;
    rg_buf b;
    rg_buf_init(&b, WEB_MAX_PAGE);
    char title[160] = "Jobs";
    int st = 503;
    sqlite3 *db = may_read ? rg_store_get(&srv->store) : NULL;
    if (!may_read) {
        st = view_shell(&b, index ? "index" : job > 0 ? "job" : "sweep", index ? 0 : job > 0 ? job : sweep);
        quantities_json(&b);
    } else if (db == NULL) {
        raw(&b, "<p class=\"err\">the database could not answer; try again</p>");
    } else {
        if (index)
            st = view_index(c, db, &b);
        else if (job > 0)
            st = view_job(db, job, &b, title, sizeof title);
        else
            st = view_sweep(srv, db, sweep, &b, title, sizeof title);
        rg_store_put(&srv->store, db);
        quantities_json(&b);
    }
    char *text = page(title, &b); /* takes b's contents (NULL after an overflow) */
    rg_buf_free(&b);
    *status = text ? st : 503;
    *body = text ? text : strdup("roughgasd: out of memory rendering the page");
    *ctype = text ? "text/html; charset=utf-8" : "text/plain; charset=utf-8";
    return 1;
}
