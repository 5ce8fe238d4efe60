/* cli.c — the parser and the help of the command table (cli.h). */
#include "cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "params.h"

const rg_cli_command *rg_cli_command_named(const char *name)
{
    for (const rg_cli_command *c = rg_cli_commands; c->name; c++)
        if (strcmp(c->name, name) == 0)
            return c;
    return NULL;
}

static int flag_index(const rg_cli_flag *flags, const char *name)
{
    for (int i = 0; flags && flags[i].name; i++)
        if (strcmp(flags[i].name, name) == 0)
            return i;
    return -1;
}

int rg_cli_usage_error(const char *cmd, const char *message, const char *field)
{
    char msg[512];
    snprintf(msg, sizeof msg, "%s (`roughgas help%s%s` lists what exists)", message,
             cmd ? " " : "", cmd ? cmd : "");
    rg_client_print_error("usage", msg, field);
    return RG_EXIT_USAGE;
}

/* Whether v is one of the choices "a|b|c". */
static int one_of(const char *v, const char *choices)
{
    size_t n = strlen(v);
    for (const char *p = choices; *p;) {
        const char *bar = strchr(p, '|');
        size_t len = bar ? (size_t)(bar - p) : strlen(p);
        if (len == n && strncmp(p, v, n) == 0)
            return 1;
        p += len + (bar != NULL);
    }
    return 0;
}

/* Checks a flag's value by its type; RG_EXIT_OK or the usage error printed. */
static int check_value(const char *cmd, const rg_cli_flag *f, const char *v)
{
    char msg[256];
    if (f->type == RG_FLAG_CHOICE && !one_of(v, f->arg)) {
        snprintf(msg, sizeof msg, "--%s takes %s, got \"%.80s\"", f->name, f->arg, v);
        return rg_cli_usage_error(cmd, msg, f->name);
    }
    if (f->type == RG_FLAG_SECONDS) {
        char *end;
        double x = strtod(v, &end);
        if (*v == '\0' || *end != '\0' || !isfinite(x) || x < 0) {
            snprintf(msg, sizeof msg, "--%s takes a number of seconds, got \"%.80s\"", f->name,
                     v);
            return rg_cli_usage_error(cmd, msg, f->name);
        }
    }
    return RG_EXIT_OK;
}

/* One flag at argv[*i] of the table flags (its values in value[]): RG_EXIT_OK, or the usage
 * error printed. */
static int take_flag(const char *cmd, const rg_cli_flag *f, int argc, char **argv, int *i,
                     const char **value)
{
    if (f->type == RG_FLAG_BARE) {
        *value = "";
        return RG_EXIT_OK;
    }
    if (*i + 1 >= argc) {
        char msg[128];
        snprintf(msg, sizeof msg, "--%s needs a value (%s)", f->name, f->arg);
        return rg_cli_usage_error(cmd, msg, f->name);
    }
    *value = argv[++*i];
    return check_value(cmd, f, *value);
}

/* The operand count of cmd against what was given. */
static int check_operands(const rg_cli_command *cmd, const rg_cli_args *a)
{
    if (cmd->noperands < 0 || a->nrest == cmd->noperands)
        return RG_EXIT_OK;
    char msg[256];
    if (a->nrest > cmd->noperands)
        snprintf(msg, sizeof msg, "`roughgas %s` takes %s, got the extra argument \"%.80s\"",
                 cmd->name, cmd->noperands ? cmd->operands : "no operands",
                 a->rest[cmd->noperands]);
    else
        snprintf(msg, sizeof msg, "`roughgas %s` takes %s", cmd->name, cmd->operands);
    int missing_id = a->nrest < cmd->noperands && strcmp(cmd->operands, "ID") == 0;
    return rg_cli_usage_error(cmd->name, msg, missing_id ? "id" : "");
}

/* The global options in the order of rg_cli_global_flags: server, token, verbose, cacert,
 * insecure. */
static void set_global(rg_client_globals *g, int k, const char *v)
{
    if (k == 0)
        g->server = v;
    else if (k == 1)
        g->token = v;
    else if (k == 2)
        g->verbose = 1;
    else if (k == 3)
        g->cacert = v;
    else
        g->insecure = 1;
}

int rg_cli_parse_globals(int argc, char **argv, rg_client_globals *g)
{
    int i = 1;
    for (; i < argc; i++) {
        int k = strncmp(argv[i], "--", 2) == 0 ? flag_index(rg_cli_global_flags, argv[i] + 2)
                                               : -1;
        if (k < 0)
            break;
        const char *v = NULL;
        if (take_flag(NULL, &rg_cli_global_flags[k], argc, argv, &i, &v) != RG_EXIT_OK)
            return -1;
        set_global(g, k, v);
    }
    return i;
}

int rg_cli_parse(const rg_cli_command *cmd, int argc, char **argv, rg_cli_args *a,
                 rg_client_globals *g)
{
    memset(a, 0, sizeof *a);
    a->cmd = cmd, a->argc = argc, a->argv = argv;
    int nflags = 0;
    while (cmd->flags && cmd->flags[nflags].name)
        nflags++;
    if (nflags > RG_CLI_MAX_FLAGS) { /* (a row of the table too long for value[]) */
        rg_client_print_error("internal", "the command has more flags than RG_CLI_MAX_FLAGS", "");
        return RG_EXIT_FAIL;
    }
    a->rest = malloc(sizeof(char *) * (size_t)(argc + 1));
    if (a->rest == NULL) {
        rg_client_print_error("out_of_memory", "out of memory parsing the arguments", "");
        return RG_EXIT_FAIL;
    }
    const char *gv[RG_CLI_MAX_FLAGS] = {NULL}; /* the global options given after the command */
    for (int i = 0; i < argc; i++) {
        const char *arg = argv[i];
        int is_flag = strncmp(arg, "--", 2) == 0 && arg[2] != '\0';
        if (is_flag && strcmp(arg, "--help") == 0) {
            rg_cli_print_command_help(stdout, cmd);
            return -1;
        }
        int k = is_flag ? flag_index(cmd->flags, arg + 2) : -1;
        int gk = is_flag && k < 0 && (cmd->traits & RG_CMD_REMOTE)
                     ? flag_index(rg_cli_global_flags, arg + 2)
                     : -1;
        int ex = RG_EXIT_OK;
        if (k >= 0)
            ex = take_flag(cmd->name, &cmd->flags[k], argc, argv, &i, &a->value[k]);
        else if (gk >= 0)
            ex = take_flag(cmd->name, &rg_cli_global_flags[gk], argc, argv, &i, &gv[gk]);
        else if (is_flag && !(cmd->traits & RG_CMD_BODY)) {
            char msg[160];
            snprintf(msg, sizeof msg, "unknown flag %.80s for `roughgas %s`", arg, cmd->name);
            ex = rg_cli_usage_error(cmd->name, msg, arg + 2);
        } else {
            /* An operand, or a job body's --name value (the value may start with '-'). */
            a->rest[a->nrest++] = argv[i];
            if (is_flag && i + 1 < argc)
                a->rest[a->nrest++] = argv[++i];
        }
        if (ex != RG_EXIT_OK)
            return ex;
    }
    a->rest[a->nrest] = NULL;
    for (int k = 0; k < RG_CLI_MAX_FLAGS && rg_cli_global_flags[k].name; k++)
        if (gv[k])
            set_global(g, k, gv[k]);
    return check_operands(cmd, a);
}

void rg_cli_args_free(rg_cli_args *a)
{
    free(a->rest);
    a->rest = NULL;
}

const char *rg_cli_value(const rg_cli_args *a, const char *flag)
{
    int k = flag_index(a->cmd->flags, flag);
    if (k < 0)
        return NULL;
    return a->value[k] ? a->value[k] : a->cmd->flags[k].def;
}

int rg_cli_given(const rg_cli_args *a, const char *flag)
{
    int k = flag_index(a->cmd->flags, flag);
    return k >= 0 && a->value[k] != NULL;
}

double rg_cli_seconds(const rg_cli_args *a, const char *flag)
{
    const char *v = rg_cli_value(a, flag);
    return v ? strtod(v, NULL) : 0.0;
}

/* ---- help */

/* "  --name ARG" padded to a column, then the help and the default. */
static void print_flag(FILE *f, const rg_cli_flag *fl)
{
    char head[64];
    snprintf(head, sizeof head, "--%s%s%s", fl->name, fl->arg ? " " : "", fl->arg ? fl->arg : "");
    fprintf(f, "  %-22s %s", head, fl->help);
    if (fl->def)
        fprintf(f, " (default %s)", fl->def);
    fputc('\n', f);
}

void rg_cli_print_usage(FILE *f)
{
    fputs("usage: roughgas [--server URL] [--token T] [--cacert FILE | --insecure] [--verbose] "
          "COMMAND …\n"
          "commands:\n",
          f);
    for (const rg_cli_command *c = rg_cli_commands; c->name; c++)
        fprintf(f, "  %-14s %s\n", c->name, c->summary);
    fputs("global options, before the command (or after a command that talks to the daemon,"
          " where they win):\n",
          f);
    for (const rg_cli_flag *fl = rg_cli_global_flags; fl->name; fl++)
        print_flag(f, fl);
    fputs("`roughgas help COMMAND` or `roughgas COMMAND --help` lists a command's flags.\n", f);
}

/* The kinds a parameter row applies to ("dsmc, md"; "" for every kind). */
static void kinds_text(const rg_param_info *p, char *buf, size_t size)
{
    size_t n = 0;
    buf[0] = '\0';
    int all = 1;
    for (int k = 0; k < RG_NKINDS; k++)
        all &= rg_param_accepts(p, (rg_kind)k);
    if (all)
        return; /* (every kind: nothing to say) */
    for (int k = 0; k < RG_NKINDS; k++)
        if (rg_param_accepts(p, (rg_kind)k))
            n += (size_t)snprintf(buf + n, n < size ? size - n : 0, "%s%s", n ? ", " : "",
                                  rg_kind_name((rg_kind)k));
}

/* Its defaults per kind: "1000 (theory), 100 (dsmc), 50 (md)", or one value for all. */
static void defaults_text(const rg_param_info *p, char *buf, size_t size)
{
    size_t n = 0;
    buf[0] = '\0';
    double first = NAN;
    int same = 1, count = 0;
    for (int k = 0; k < RG_NKINDS; k++)
        if (rg_param_accepts(p, (rg_kind)k)) {
            double d = rg_param_default(p, (rg_kind)k);
            if (count++ && d != first)
                same = 0;
            first = count == 1 ? d : first;
        }
    for (int k = 0; k < RG_NKINDS; k++) {
        if (!rg_param_accepts(p, (rg_kind)k))
            continue;
        double def = rg_param_default(p, (rg_kind)k);
        char v[32];
        if (p->type == RG_PT_CHOICE)
            snprintf(v, sizeof v, "%s", def == RG_SPACING_LOG ? "log" : "linear");
        else if (p->type == RG_PT_REAL_OR_AUTO && def < 0)
            snprintf(v, sizeof v, "auto");
        else
            snprintf(v, sizeof v, "%g", def);
        n += (size_t)snprintf(buf + n, n < size ? size - n : 0, "%s%s", n ? ", " : "", v);
        if (!same)
            n += (size_t)snprintf(buf + n, n < size ? size - n : 0, " (%s)",
                                  rg_kind_name((rg_kind)k));
        else
            break;
    }
}

/* The job parameters from core's parameter table, as --name value flags. */
static void print_job_params(FILE *f)
{
    int n;
    const rg_param_info *t = rg_param_table(&n);
    fputs("job parameters (--name value; a value that reads as a number is sent as one; or the\n"
          "whole job as JSON on stdin with -):\n",
          f);
    for (int i = 0; i < n; i++) {
        char kinds[64], defs[128], head[64];
        kinds_text(&t[i], kinds, sizeof kinds);
        snprintf(head, sizeof head, "--%s", t[i].name);
        if (strcmp(t[i].name, "kind") == 0) {
            char list[96];
            rg_kind_list(list, sizeof list);
            fprintf(f, "  %-22s the engine: %s (default theory, with flags)\n", head, list);
            continue;
        }
        fprintf(f, "  %-22s %s%s%s", head, t[i].meaning, kinds[0] ? "; " : "", kinds);
        if (t[i].required) {
            fputs(" (required)\n", f);
        } else {
            defaults_text(&t[i], defs, sizeof defs);
            fprintf(f, " (default %s)\n", defs);
        }
    }
}

void rg_cli_print_command_help(FILE *f, const rg_cli_command *cmd)
{
    fprintf(f, "usage: roughgas %s%s%s\n  %s\n", cmd->name, cmd->operands[0] ? " " : "",
            cmd->operands, cmd->summary);
    if (cmd->flags && cmd->flags[0].name) {
        fputs("flags:\n", f);
        for (const rg_cli_flag *fl = cmd->flags; fl->name; fl++)
            print_flag(f, fl);
    }
    if (cmd->traits & RG_CMD_BODY)
        print_job_params(f);
    if (cmd->more_help)
        cmd->more_help(f);
    if (cmd->traits & RG_CMD_REMOTE) {
        fputs("global options (here or before the command):\n", f);
        for (const rg_cli_flag *fl = rg_cli_global_flags; fl->name; fl++)
            print_flag(f, fl);
    }
}

rg_poll rg_cli_poll(const rg_cli_args *a)
{
    rg_cli_args defaults;
    if (a == NULL || flag_index(a->cmd->flags, "retry") < 0) {
        memset(&defaults, 0, sizeof defaults);
        defaults.cmd = rg_cli_command_named("wait");
        a = &defaults;
    }
    rg_poll p = {rg_cli_seconds(a, "interval"), rg_cli_seconds(a, "timeout"),
                 rg_cli_seconds(a, "retry")};
    return p;
}
