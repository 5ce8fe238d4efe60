/* labels.c — `roughgas label ID --add x,y --remove z [--sweep]`: the labels of the caller's own
 * interest in a job or sweep (POST /v1/jobs/ID/labels, /v1/sweeps/ID/labels; docs/API.md,
 * "Shared jobs"). */
#include <stdlib.h>
#include <string.h>

#include "cli.h"

/* A comma-separated list of labels as a JSON array (empty items skipped); NULL when out of
 * memory. */
static json_t *label_list(const char *csv)
{
    json_t *a = json_array();
    const char *p = csv;
    while (a && p && *p) {
        size_t n = strcspn(p, ",");
        if (n > 0 && json_array_append_new(a, json_stringn(p, n)) != 0) {
            json_decref(a);
            return NULL;
        }
        p += n + (p[n] == ',');
    }
    return a;
}

int rg_cmd_label(rg_conn *c, const rg_cli_args *a)
{
    const char *add = rg_cli_value(a, "add"), *rm = rg_cli_value(a, "remove");
    if (add == NULL && rm == NULL)
        return rg_cli_usage_error(a->cmd->name, "give --add or --remove (or both)", "add");
    char path[512];
    if (rg_client_id_path(path, sizeof path, rg_cli_given(a, "sweep") ? "/v1/sweeps" : "/v1/jobs",
                          a->rest[0], "/labels") != 0)
        return rg_cli_usage_error(a->cmd->name, "id too long", "id");
    json_t *body = json_object(), *la = add ? label_list(add) : NULL,
           *lr = rm ? label_list(rm) : NULL;
    int bad = body == NULL || (add && la == NULL) || (rm && lr == NULL);
    if (!bad && la)
        bad = json_object_set(body, "add", la);
    if (!bad && lr)
        bad = json_object_set(body, "remove", lr);
    json_decref(la);
    json_decref(lr);
    if (bad) {
        json_decref(body);
        return rg_cli_usage_error(a->cmd->name, "out of memory", "add");
    }
    rg_reply r;
    int ex = rg_client_send(c, "POST", path, body, &r); /* (takes body) */
    if (ex != RG_EXIT_OK)
        return ex;
    rg_client_print_text(stdout, r.body, r.len);
    rg_reply_free(&r);
    return RG_EXIT_OK;
}
