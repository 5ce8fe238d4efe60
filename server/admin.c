/* admin.c — the daemon's offline commands on its database: accounts (roughgasd user …), the
 * clean-up of old failed and cancelled jobs or of one user's finished ones (roughgasd clean …)
 * and a copy through SQLite's online backup (roughgasd backup DEST). They open the store as the
 * daemon does (migrations applied) and may run while it serves: SQLite serializes the writes,
 * and the daemon reads accounts at every request. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "server.h"

static int fail(const char *msg, const char *arg)
{
    fprintf(stderr, "roughgasd: %s%s%s\n", msg, arg ? " " : "", arg ? arg : "");
    return 2;
}

/* Takes --db PATH and --role R / --older-than D out of argv; the rest are the words. */
typedef struct {
    const char *db, *role, *older, *user;
    const char *word[3];
    int n;
} admin_args;

static int parse(int argc, char **argv, admin_args *a)
{
    memset(a, 0, sizeof *a);
    a->db = "var/roughgas.db";
    for (int i = 1; i < argc; i++) {
        const char **opt = strcmp(argv[i], "--db") == 0           ? &a->db
                           : strcmp(argv[i], "--role") == 0       ? &a->role
                           : strcmp(argv[i], "--older-than") == 0 ? &a->older
                           : strcmp(argv[i], "--user") == 0       ? &a->user
                                                                  : NULL;
        if (opt) {
            if (i + 1 >= argc)
                return fail(argv[i], "needs a value");
            *opt = argv[++i];
        } else if (a->n < 3 && argv[i][0] != '-') {
            a->word[a->n++] = argv[i];
        } else {
            return fail("unexpected argument", argv[i]);
        }
    }
    return 0;
}

/* A new token for a user: printed once, only its hash stored. */
static int issue_token(sqlite3 *db, const char *name, rg_role role, int add)
{
    char token[RG_TOKEN_LEN + 1], hash[RG_HASH_HEX];
    if (rg_token_new(token) != RG_OK || rg_sha256_hex(token, RG_TOKEN_LEN, hash) != RG_OK)
        return fail("cannot make a random token", NULL);
    rg_status st = add ? rg_store_user_add(db, name, role, hash)
                       : rg_store_user_set_token(db, name, hash);
    if (st == RG_ECONFLICT)
        return fail("a user with this name exists already (roughgasd user token NAME gives "
                    "them a new token):", name);
    if (st == RG_ENOTFOUND)
        return fail("no such user:", name);
    if (st != RG_OK)
        return fail("the database refused the change", NULL);
    printf("%s\n", token);
    fprintf(stderr, "roughgasd: %s %s%s%s; the token above is shown once: give it to them "
                    "(Authorization: Bearer TOKEN, or roughgas --token TOKEN)\n",
            add ? "added" : "new token for", name, add ? " as " : "", add ? rg_role_name(role) : "");
    return 0;
}

static int user_cmd(sqlite3 *db, const admin_args *a)
{
    const char *verb = a->n > 0 ? a->word[0] : "";
    const char *name = a->n > 1 ? a->word[1] : NULL;
    if (strcmp(verb, "list") == 0) {
        json_t *o;
        if (rg_store_user_list(db, &o) != RG_OK)
            return fail("cannot list the users", NULL);
        size_t i;
        json_t *u;
        printf("%-24s %-7s %19s %14s %14s\n", "name", "role", "queued_core_seconds",
               "stored_bytes", "expected_bytes");
        json_array_foreach(json_object_get(o, "users"), i, u)
            printf("%-24s %-7s %19.0f %14.0f %14.0f\n", json_string_value(json_object_get(u, "name")),
                   json_string_value(json_object_get(u, "role")),
                   json_number_value(json_object_get(u, "queued_seconds")),
                   json_number_value(json_object_get(u, "stored_bytes")),
                   json_number_value(json_object_get(u, "expected_bytes")));
        json_decref(o);
        return 0;
    }
    if (name == NULL || !rg_user_name_ok(name))
        return fail("a user name is 1 to 64 of A-Z a-z 0-9 _ . -; got", name ? name : "none");
    if (strcmp(verb, "add") == 0) {
        rg_role role = rg_role_from_name(a->role);
        if (role == RG_ROLE_NONE)
            return fail("user add NAME needs --role reader, member or admin", NULL);
        return issue_token(db, name, role, 1);
    }
    if (strcmp(verb, "token") == 0)
        return issue_token(db, name, RG_ROLE_NONE, 0);
    if (strcmp(verb, "remove") == 0) {
        rg_status st = rg_store_user_remove(db, name);
        if (st != RG_OK)
            return fail(st == RG_ENOTFOUND ? "no such user:" : "cannot remove", name);
        fprintf(stderr, "roughgasd: removed %s (their jobs stay, owned by nobody)\n", name);
        return 0;
    }
    return fail("user wants add, token, remove or list; got", verb);
}

static int clean_cmd(sqlite3 *db, const admin_args *a)
{
    char *end = NULL;
    double days = a->older ? strtod(a->older, &end) : a->user ? 0.0 : -1;
    if ((a->older == NULL && a->user == NULL) || (end && *end) || !(days >= 0 && days <= 1e5) ||
        a->n > 0)
        return fail("clean needs --older-than DAYS (a number >= 0) or --user NAME", NULL);
    int64_t n = 0;
    if (a->user) {
        double freed = 0.0;
        rg_status st = rg_store_clean_user(db, a->user, rg_now() - days * 86400.0, &n, &freed);
        if (st == RG_ENOTFOUND)
            return fail("no such user:", a->user);
        if (st != RG_OK)
            return fail("the clean-up failed", NULL);
        printf("%lld finished job(s) of %s older than %g days deleted, %.0f bytes freed\n",
               (long long)n, a->user, days, freed);
        return 0;
    }
    if (rg_store_clean(db, rg_now() - days * 86400.0, &n) != RG_OK)
        return fail("the clean-up failed", NULL);
    printf("%lld failed or cancelled job(s) older than %g days deleted\n", (long long)n, days);
    return 0;
}

/* A copy of the database while the daemon runs; restore by starting the daemon on it. */
static int backup_cmd(sqlite3 *db, const admin_args *a)
{
    if (a->n != 1 || a->older || a->user || a->role)
        return fail("backup needs DEST (a new file) and at most --db PATH", NULL);
    rg_error err;
    rg_error_clear(&err);
    if (rg_store_backup(db, a->word[0], &err) != RG_OK)
        return fail(err.message, NULL);
    fprintf(stderr, "roughgasd: backed up to %s (start roughgasd --db %s to restore)\n",
            a->word[0], a->word[0]);
    return 0;
}

int rg_admin_main(int argc, char **argv)
{
    admin_args a;
    if (parse(argc, argv, &a))
        return 2;
    rg_store st;
    rg_error err;
    if (rg_store_open(&st, a.db, &err) != RG_OK) {
        fprintf(stderr, "roughgasd: %s\n", err.message);
        return 1;
    }
    sqlite3 *db = rg_store_get(&st);
    int rc = db == NULL                   ? fail("cannot open", a.db)
             : strcmp(argv[0], "user") == 0 ? user_cmd(db, &a)
             : strcmp(argv[0], "backup") == 0 ? backup_cmd(db, &a)
                                          : clean_cmd(db, &a);
    rg_store_put(&st, db);
    rg_store_close(&st);
    return rc;
}
