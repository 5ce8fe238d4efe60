/* cli.h — the roughgas command line as one table (main.c): one row per command with its
 * operands, summary, handler and flags (each with its argument, default and help). The parser,
 * `roughgas help`, `roughgas help CMD` and `roughgas CMD --help` all read it (cli.c). */
#ifndef RG_CLI_H
#define RG_CLI_H

#include <stdio.h>

#include "client.h"

typedef enum {
    RG_FLAG_BARE,    /* --name, no value */
    RG_FLAG_TEXT,    /* --name VALUE */
    RG_FLAG_CHOICE,  /* --name VALUE, VALUE one of arg's "a|b|c" */
    RG_FLAG_SECONDS, /* --name S, a number of seconds >= 0 */
} rg_flag_type;

typedef struct {
    const char *name; /* without the dashes */
    rg_flag_type type;
    const char *arg;  /* the value's placeholder in the help ("S", "csv|json"); NULL when bare */
    const char *def;  /* the value when the flag is absent (NULL: none); shown in the help */
    const char *help;
} rg_cli_flag;

enum {
    RG_CMD_REMOTE = 1, /* takes the global options (--server, --token, --verbose) after it too */
    RG_CMD_BODY = 2,   /* --name value pairs that are no flag of the command make a job body */
};

/* What a command was given: its flags' values and the rest (operands, and for a RG_CMD_BODY
 * command the --name value pairs of the job body). */
typedef struct rg_cli_args rg_cli_args;
typedef int (*rg_cli_handler)(const rg_cli_args *a, const rg_client_globals *g);
/* A command over the API: called with the connection open to the daemon of the globals. */
typedef int (*rg_cli_api_handler)(rg_conn *c, const rg_cli_args *a);

#define RG_CLI_MAX_FLAGS 16

typedef struct {
    const char *name;
    const char *operands; /* for the help: "ID", "1|2|3|4|all", "(--name value … | -)" */
    int noperands;        /* operands it takes exactly, or -1: not counted (the handler checks) */
    unsigned traits;      /* RG_CMD_* */
    rg_cli_handler run;    /* either this … */
    rg_cli_api_handler api; /* … or this */
    const char *summary;
    const rg_cli_flag *flags; /* ends with a row whose name is NULL */
    void (*more_help)(FILE *f); /* what else its help says (NULL: nothing) */
} rg_cli_command;

struct rg_cli_args {
    const rg_cli_command *cmd;
    int argc;    /* the arguments after the command, as given */
    char **argv;
    const char *value[RG_CLI_MAX_FLAGS]; /* per row of cmd->flags: the value given, "" for a
                                            bare flag given, NULL when absent */
    int nrest;
    char **rest; /* NULL-terminated */
};

/* The command table and the global options (main.c). */
extern const rg_cli_command rg_cli_commands[];
extern const rg_cli_flag rg_cli_global_flags[];

/* The row of a command, or NULL. */
const rg_cli_command *rg_cli_command_named(const char *name);

/* Parses the global options before the command into *g: the index of the command in argv
 * (argc when there is none), or -1 with the usage error printed. */
int rg_cli_parse_globals(int argc, char **argv, rg_client_globals *g);

/* Parses argv (after the command) for cmd: flags by the table, the global options into *g when
 * cmd is RG_CMD_REMOTE, the rest into a->rest. Returns RG_EXIT_OK, RG_EXIT_USAGE with the error
 * printed (an unknown flag, a missing or bad value, a wrong number of operands), or -1 when
 * --help was asked (the help printed on stdout). rg_cli_args_free after any of them. */
int rg_cli_parse(const rg_cli_command *cmd, int argc, char **argv, rg_cli_args *a,
                 rg_client_globals *g);
void rg_cli_args_free(rg_cli_args *a);

/* The value of a flag of the command: the one given, else its default (NULL: neither). */
const char *rg_cli_value(const rg_cli_args *a, const char *flag);
/* Whether a bare flag was given. */
int rg_cli_given(const rg_cli_args *a, const char *flag);
/* A RG_FLAG_SECONDS flag's value (checked by the parser), else its default, else 0. */
double rg_cli_seconds(const rg_cli_args *a, const char *flag);

/* The handlers of the table's rows: figure.c, and the API commands (remote.c). */
int rg_client_figure(const rg_cli_args *a, const rg_client_globals *g);
void rg_client_figure_help(FILE *f); /* the figures, from figure.c's table */
int rg_cmd_submit(rg_conn *c, const rg_cli_args *a);
int rg_cmd_status(rg_conn *c, const rg_cli_args *a);
int rg_cmd_wait(rg_conn *c, const rg_cli_args *a);
int rg_cmd_cancel(rg_conn *c, const rg_cli_args *a);
int rg_cmd_label(rg_conn *c, const rg_cli_args *a); /* labels.c */
int rg_cmd_result(rg_conn *c, const rg_cli_args *a);
int rg_cmd_curves(rg_conn *c, const rg_cli_args *a);
int rg_cmd_distributions(rg_conn *c, const rg_cli_args *a);
int rg_cmd_sweep(rg_conn *c, const rg_cli_args *a);
int rg_cmd_list(rg_conn *c, const rg_cli_args *a); /* listing.c: list, sweeps, find */
int rg_cmd_sweeps(rg_conn *c, const rg_cli_args *a);
int rg_cmd_find(rg_conn *c, const rg_cli_args *a);
int rg_cmd_health(rg_conn *c, const rg_cli_args *a);
int rg_cmd_metrics(rg_conn *c, const rg_cli_args *a);

/* A command's --interval, --timeout and --retry (those of `wait`, defaults, for NULL). */
rg_poll rg_cli_poll(const rg_cli_args *a);

/* `roughgas help`: every command and the global options. */
void rg_cli_print_usage(FILE *f);
/* `roughgas help CMD`, `roughgas CMD --help`: its operands, flags, and for a command that takes
 * a job body the job parameters (core's parameter table). */
void rg_cli_print_command_help(FILE *f, const rg_cli_command *cmd);

/* A usage error: the JSON error on stderr and a pointer to the help; returns RG_EXIT_USAGE. */
int rg_cli_usage_error(const char *cmd, const char *message, const char *field);

#endif
