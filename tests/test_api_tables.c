/* test_api_tables.c — the daemon's tables against their documentation: every route of the route
 * table (server/routes.c) is a row of docs/API.md's route table with the same method, path,
 * query parameters and role, and every documented route is one of the table's; the same for the
 * daemon's options (server/options.c) and their table in docs/API.md. The error table of
 * server/errors.h: every code has a name and an HTTP status. And the job states of the store's
 * SQL come from core/jobstate.h (a misspelt one is refused). */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api.h"
#include "buf.h"
#include "options.h"
#include "store_internal.h"
#include "testlib.h"

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    rg_buf b;
    rg_buf_init(&b, 1 << 22);
    char chunk[4096];
    size_t n;
    while ((n = fread(chunk, 1, sizeof chunk, f)) > 0)
        if (rg_buf_add(&b, chunk, n) != RG_OK)
            break;
    fclose(f);
    return rg_buf_take(&b);
}

/* The lines between the comment that starts with begin and the one that starts with end. */
static char *section(const char *doc, const char *begin, const char *end)
{
    const char *a = strstr(doc, begin), *b = a ? strstr(a, end) : NULL;
    if (b == NULL)
        return NULL;
    return strndup(a, (size_t)(b - a));
}

/* The names of a documented query ("a=&b=x,y&c=z]") into out, comma-separated. */
static void doc_query(const char *q, char *out, size_t size)
{
    out[0] = '\0';
    while (q && *q) {
        size_t l = strcspn(q, "=&]");
        size_t o = strlen(out);
        snprintf(out + o, size - o, "%s%.*s", o ? "," : "", (int)l, q);
        q = strchr(q, '&');
        if (q)
            q++;
    }
}

/* Same names, in any order. */
static int same_list(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    for (const char *p = a; *p; p++)
        na += *p == ',';
    for (const char *p = b; *p; p++)
        nb += *p == ',';
    if ((a[0] == '\0') != (b[0] == '\0') || na != nb)
        return 0;
    for (const char *p = a; *p;) {
        size_t l = strcspn(p, ",");
        if (!rg_list_has(b, p, l))
            return 0;
        p += l + (p[l] == ',');
    }
    return 1;
}

static const char *role_word(rg_role r)
{
    return r == RG_ROLE_NONE ? "public" : rg_role_name(r);
}

static void check_routes(const char *doc)
{
    char *t = section(doc, "<!-- the API's routes", "<!-- end of the API's routes");
    if (!CHECK(t != NULL, "docs/API.md marks its route table"))
        return;
    int n;
    const rg_route *rt = rg_routes(&n);
    int *seen = calloc((size_t)n, sizeof *seen);
    int rows = 0;
    for (char *line = strtok(t, "\n"); line && seen; line = strtok(NULL, "\n")) {
        char method[16], spec[400], role[16];
        if (sscanf(line, "| `%15s %399[^`]` | %15[a-z] |", method, spec, role) != 3)
            continue;
        rows++;
        char path[200], query[400];
        size_t pl = strcspn(spec, "?[");
        snprintf(path, sizeof path, "%.*s", (int)pl, spec);
        const char *q = strchr(spec, '?');
        doc_query(q ? q + 1 : NULL, query, sizeof query);
        int found = -1;
        for (int i = 0; i < n; i++)
            if (strcmp(rt[i].method, method) == 0 && strcmp(rt[i].path, path) == 0)
                found = i;
        if (!CHECK(found >= 0, "docs/API.md documents %s %s, which is no route of the table",
                   method, path))
            continue;
        seen[found]++;
        CHECK(same_list(rt[found].query, query), "%s %s: the table takes \"%s\", the docs \"%s\"",
              method, path, rt[found].query, query);
        CHECK(strcmp(role, role_word(rt[found].role)) == 0, "%s %s: role %s in the table, %s in "
              "the docs", method, path, role_word(rt[found].role), role);
    }
    CHECK(rows > 0, "docs/API.md's route table has rows (%d)", rows);
    for (int i = 0; seen && i < n; i++)
        CHECK(seen[i] == 1, "route %s %s is documented %d times in docs/API.md (once wanted)",
              rt[i].method, rt[i].path, seen[i]);
    free(seen);
    free(t);
}

static void check_options(const char *doc)
{
    char *t = section(doc, "<!-- the daemon's options", "<!-- end of the daemon's options");
    if (!CHECK(t != NULL, "docs/API.md marks its option table"))
        return;
    int n;
    const rg_option *op = rg_options(&n);
    int *seen = calloc((size_t)n, sizeof *seen);
    int rows = 0;
    for (char *line = strtok(t, "\n"); line && seen; line = strtok(NULL, "\n")) {
        char name[64], rest[200] = "";
        if (sscanf(line, "| `%63[^ `]%199[^`]` |", name, rest) < 1 || strncmp(name, "--", 2) != 0)
            continue;
        rows++;
        int found = -1;
        for (int i = 0; i < n; i++)
            if (strcmp(op[i].name, name) == 0)
                found = i;
        if (!CHECK(found >= 0, "docs/API.md documents %s, which is no option of the table", name))
            continue;
        seen[found]++;
        char arg[64] = "", dflt[64] = "";
        sscanf(rest, " %63s", arg);
        char *bar = strstr(arg, "\\|"); /* a | escaped in a Markdown cell */
        if (bar)
            memmove(bar, bar + 1, strlen(bar));
        const char *cell = strstr(line, "` |");
        if (cell)
            sscanf(cell + 3, " %63[^|]", dflt);
        for (size_t l = strlen(dflt); l > 0 && dflt[l - 1] == ' ';)
            dflt[--l] = '\0';
        CHECK(strcmp(arg, op[found].arg ? op[found].arg : "") == 0,
              "%s: argument %s in the table, %s in the docs", name,
              op[found].arg ? op[found].arg : "(none)", arg[0] ? arg : "(none)");
        CHECK(strcmp(dflt, op[found].dflt) == 0, "%s: default \"%s\" in the table, \"%s\" in the "
              "docs", name, op[found].dflt, dflt);
    }
    CHECK(rows > 0, "docs/API.md's option table has rows (%d)", rows);
    for (int i = 0; seen && i < n; i++)
        CHECK(seen[i] == 1, "option %s is documented %d times in docs/API.md (once wanted)",
              op[i].name, seen[i]);
    free(seen);
    free(t);
}

static void check_codes(void)
{
    /* The daemon's codes follow the core's without a gap: each has a name and a status. */
    for (int c = 0; c >= (int)RG_EBUSY; c--) {
        const char *name = rg_code_name((rg_status)c);
        int http = rg_code_http((rg_status)c);
        CHECK(strcmp(name, "unknown") != 0 && http >= 200 && http < 600,
              "code %d: name %s, HTTP %d", c, name, http);
    }
    CHECK(rg_code_http(RG_EINVAL) == 400 && rg_code_http(RG_EQUOTA) == 429 &&
              strcmp(rg_code_name(RG_EQUOTA), "quota_exceeded") == 0 &&
              strcmp(rg_code_name(RG_ETIMEOUT), "time_limit") == 0,
          "codes keep their names and statuses");
    CHECK(rg_code_http((rg_status)-999) == 500 &&
              strcmp(rg_code_name((rg_status)-999), "unknown") == 0,
          "a value that is no code: 500, unknown");
}

static void check_state_sql(void)
{
    char dir[] = "/tmp/rg_tables_XXXXXX", path[64];
    if (!CHECK(mkdtemp(dir) != NULL, "temporary directory"))
        return;
    snprintf(path, sizeof path, "%s/t.db", dir);
    rg_store st;
    rg_error err;
    if (CHECK(rg_store_open(&st, path, &err) == RG_OK, "a store opens: %s", err.message)) {
        sqlite3 *db = rg_store_get(&st);
        sqlite3_stmt *s = store_prep(db, "SELECT :queued || ',' || :cancelled || ',' || ?1");
        sqlite3_bind_text(s, 1, "x", -1, SQLITE_STATIC);
        CHECK(s && sqlite3_step(s) == SQLITE_ROW &&
                  strcmp(store_col_text(s, 0), "queued,cancelled,x") == 0,
              "SQL names the states from the table, beside a numbered parameter (%s)",
              s ? store_col_text(s, 0) : "no statement");
        sqlite3_finalize(s);
        CHECK(store_prep(db, "SELECT count(*) FROM jobs WHERE state=:queud") == NULL,
              "a misspelt state is refused");
        rg_store_put(&st, db);
        rg_store_close(&st);
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    CHECK(system(cmd) == 0, "temporary directory removed");
}

int main(void)
{
    char *doc = slurp(RG_SOURCE_DIR "/docs/API.md");
    if (!CHECK(doc != NULL, "read docs/API.md"))
        return rg_test_done();
    check_routes(doc);
    check_options(doc);
    check_codes();
    check_state_sql();
    free(doc);
    return rg_test_done();
}
