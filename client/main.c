/* main.c — `roughgas`: run a job locally, or talk to roughgasd over HTTP. The command table:
 * every command, its flags and its help, in one place (cli.h). */
#include <gsl/gsl_errno.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "reproduce.h"

const rg_cli_flag rg_cli_global_flags[] = {
    {"server", RG_FLAG_TEXT, "URL", NULL,
     "the daemon (else $ROUGHGAS_SERVER, else " RG_DEFAULT_SERVER ")"},
    {"token", RG_FLAG_TEXT, "T", NULL,
     "sent as Authorization: Bearer T on every request (else $ROUGHGAS_TOKEN)"},
    {"verbose", RG_FLAG_BARE, NULL, NULL,
     "the HTTP exchanges (headers sent and received) on stderr"},
    {"cacert", RG_FLAG_TEXT, "FILE", NULL,
     "https: trust the CAs in FILE (else $CURL_CA_BUNDLE, $SSL_CERT_FILE, the system's)"},
    {"insecure", RG_FLAG_BARE, NULL, NULL, "https: check no certificate (warned on stderr)"},
    {NULL, 0, NULL, NULL, NULL},
};

/* Waiting for a job or a sweep (wait, submit --wait, sweep --wait, and the figures). */
#define POLL_FLAGS                                                                                 \
    {"interval", RG_FLAG_SECONDS, "S", "0.5", "the longest pause between two polls, s"},           \
        {"timeout", RG_FLAG_SECONDS, "S", "0", "give up after S seconds; 0: never"},              \
        {"retry", RG_FLAG_SECONDS, "S", "30",                                                      \
         "how long a daemon that does not answer is retried (a restart requeues its jobs)"}
#define LABEL_FLAG                                                                                 \
    {"label", RG_FLAG_TEXT, "TEXT", NULL,                                                          \
     "names it for its submitter (1-128 printable characters; not part of the cache key)"}
#define END_FLAGS {NULL, 0, NULL, NULL, NULL}

static const rg_cli_flag run_flags[] = {
    {"local", RG_FLAG_BARE, NULL, NULL, "required: the job runs in this process"},
    {"curves", RG_FLAG_CHOICE, "csv|json", NULL, "print only the curves (CSV for gnuplot)"},
    END_FLAGS,
};
static const rg_cli_flag submit_flags[] = {
    {"wait", RG_FLAG_BARE, NULL, NULL, "wait for the job to end and print its final state"},
    POLL_FLAGS,
    LABEL_FLAG,
    END_FLAGS,
};
static const rg_cli_flag wait_flags[] = {POLL_FLAGS, END_FLAGS};
static const rg_cli_flag label_flags[] = {
    {"add", RG_FLAG_TEXT, "L[,L…]", NULL, "labels to add to your interest in it"},
    {"remove", RG_FLAG_TEXT, "L[,L…]", NULL, "labels to remove from it"},
    {"sweep", RG_FLAG_BARE, NULL, NULL, "ID is a sweep's"},
    END_FLAGS,
};
static const rg_cli_flag curves_flags[] = {
    {"quantity", RG_FLAG_TEXT, "Q[,Q…]", NULL,
     "only these curves (theta, a20, a02, a11, a00_1, …)"},
    {"format", RG_FLAG_CHOICE, "csv|json", "json", "CSV (for gnuplot) or JSON"},
    END_FLAGS,
};
static const rg_cli_flag sweep_flags[] = {
    {"wait", RG_FLAG_BARE, NULL, NULL, "wait for every point to end"},
    {"format", RG_FLAG_CHOICE, "csv|json", "json",
     "the sweep as JSON or as a CSV table (one block per alpha)"},
    POLL_FLAGS,
    LABEL_FLAG,
    END_FLAGS,
};
#define LISTING_FLAGS                                                                              \
    {"kind", RG_FLAG_TEXT, "K", NULL, "only this kind (theory, dsmc, md, …)"},                     \
        {"label", RG_FLAG_TEXT, "TEXT", NULL, "only this label"},                                  \
        {"user", RG_FLAG_TEXT, "NAME", NULL, "only this user's"},                                  \
        {"alpha", RG_FLAG_TEXT, "A", NULL, "only at this normal restitution"},                     \
        {"beta", RG_FLAG_TEXT, "B", NULL, "only at this tangential restitution"},                  \
        {"since", RG_FLAG_TEXT, "WHEN", NULL,                                                      \
         "only those created since WHEN: YYYY-MM-DD[THH:MM] (UTC), 3d, 12h, 30m, or Unix s"},     \
        {"oldest", RG_FLAG_BARE, NULL, NULL, "oldest first (the default: newest first)"},          \
        {"limit", RG_FLAG_TEXT, "N", NULL, "at most N a page (the daemon's default: 100)"},        \
        {"after", RG_FLAG_TEXT, "ID", NULL, "the page after ID (the answer's \"next\")"},          \
        {"all", RG_FLAG_BARE, NULL, NULL, "follow the pages to the end and print one list"},       \
        {"format", RG_FLAG_CHOICE, "table|json|csv", NULL,                                         \
         "a table (the default on a terminal), JSON (the default elsewhere) or CSV"}
static const rg_cli_flag list_flags[] = {
    {"status", RG_FLAG_TEXT, "S", NULL, "only jobs in this state (queued, running, succeeded, …)"},
    {"state", RG_FLAG_TEXT, "S", NULL, "the same as --status"},
    LISTING_FLAGS,
    END_FLAGS,
};
static const rg_cli_flag sweeps_flags[] = {LISTING_FLAGS, END_FLAGS};
static const rg_cli_flag find_flags[] = {
    {"kind", RG_FLAG_TEXT, "K", NULL, "only jobs of this kind"},
    {"alpha", RG_FLAG_TEXT, "A", NULL, "normal restitution"},
    {"beta", RG_FLAG_TEXT, "B", NULL, "tangential restitution"},
    {"kappa", RG_FLAG_TEXT, "K", NULL, "reduced moment of inertia"},
    {"quantity", RG_FLAG_TEXT, "Q[,Q…]", NULL, "only these curves"},
    {"limit", RG_FLAG_TEXT, "N", NULL, "at most N jobs"},
    {"after", RG_FLAG_TEXT, "ID", NULL, "the page after job ID (the answer's \"next\")"},
    {"format", RG_FLAG_CHOICE, "json|csv", "json",
     "JSON, or CSV: per job a \"# job ID {parameters}\" line, a header and the rows, blocks two "
     "blank lines apart (gnuplot's index)"},
    END_FLAGS,
};
static const rg_cli_flag figure_flags[] = {
    {"out", RG_FLAG_TEXT, "DIR", ".", "where the images, scripts and data files go"},
    {"format", RG_FLAG_CHOICE, "png|svg|pdf", "png", "the image format"},
    {"width", RG_FLAG_TEXT, "PX", "1100", "image width, 200 to 10000 pixels"},
    {"height", RG_FLAG_TEXT, "PX", "620", "image height, 150 to 10000 pixels"},
    {"particles", RG_FLAG_TEXT, "N", "20000", "with a daemon: particles of each simulation"},
    {"replicas", RG_FLAG_TEXT, "R", "4", "with a daemon: replicas of each simulation"},
    {"collisions", RG_FLAG_TEXT, "N_MAX", "200", "with a daemon: collisions per particle"},
    {"md", RG_FLAG_BARE, NULL, NULL, "with a daemon: MD points beside the DSMC ones (slow)"},
    {"grid", RG_FLAG_TEXT, "N", "100", "figure map: N x N points of (alpha, beta), 2 to 100"},
    END_FLAGS,
};
static const rg_cli_flag reproduce_flags[] = {
    {"size", RG_FLAG_CHOICE, "quick|paper|full", "quick", "the size of every run (the table below)"},
    {"out", RG_FLAG_TEXT, "DIR", "reproduction", "where report.html, report.md, claims.json go"},
    END_FLAGS,
};
static const rg_cli_flag no_flags[] = {END_FLAGS};

static int cmd_run(const rg_cli_args *a, const rg_client_globals *g)
{
    (void)g;
    return rg_client_run_local(a->argc, a->argv);
}

static int cmd_version(const rg_cli_args *a, const rg_client_globals *g)
{
    (void)a, (void)g;
    return rg_client_version();
}

static int cmd_help(const rg_cli_args *a, const rg_client_globals *g)
{
    (void)g;
    if (a->nrest == 0) {
        rg_cli_print_usage(stdout);
        return RG_EXIT_OK;
    }
    const rg_cli_command *c = a->nrest == 1 ? rg_cli_command_named(a->rest[0]) : NULL;
    if (c == NULL) {
        char msg[160];
        snprintf(msg, sizeof msg, "no command \"%.80s\"", a->rest[a->nrest > 1]);
        return rg_cli_usage_error(NULL, msg, "command");
    }
    rg_cli_print_command_help(stdout, c);
    return RG_EXIT_OK;
}

#define BODY "(--name value … | -)"
const rg_cli_command rg_cli_commands[] = {
    {"run", "--local " BODY, -1, RG_CMD_BODY, cmd_run, NULL,
     "run a job in this process: the result JSON on stdout", run_flags, NULL},
    {"submit", BODY, -1, RG_CMD_BODY | RG_CMD_REMOTE, NULL, rg_cmd_submit,
     "submit a job to the daemon (POST /v1/jobs; a known job is a cache hit)", submit_flags, NULL},
    {"status", "ID", 1, RG_CMD_REMOTE, NULL, rg_cmd_status,
     "a job's state, progress and parameters (GET /v1/jobs/ID)", no_flags, NULL},
    {"wait", "ID", 1, RG_CMD_REMOTE, NULL, rg_cmd_wait,
     "wait for a job to end (a progress bar on a terminal); exit 1 unless it succeeded",
     wait_flags, NULL},
    {"cancel", "ID", 1, RG_CMD_REMOTE, NULL, rg_cmd_cancel,
     "withdraw your interest in a job; it stops once no one wants it (DELETE /v1/jobs/ID)",
     no_flags, NULL},
    {"label", "ID", 1, RG_CMD_REMOTE, NULL, rg_cmd_label,
     "add or remove your labels on a job or sweep (POST /v1/jobs/ID/labels)", label_flags, NULL},
    {"result", "ID", 1, RG_CMD_REMOTE, NULL, rg_cmd_result,
     "a job's result document (GET /v1/jobs/ID/result)", no_flags, NULL},
    {"curves", "ID", 1, RG_CMD_REMOTE, NULL, rg_cmd_curves,
     "a job's curves vs N (GET /v1/jobs/ID/curves)", curves_flags, NULL},
    {"distributions", "ID", 1, RG_CMD_REMOTE, NULL, rg_cmd_distributions,
     "a job's marginal distributions (GET /v1/jobs/ID/distributions)", no_flags, NULL},
    {"sweep", BODY " | ID", -1, RG_CMD_BODY | RG_CMD_REMOTE, NULL, rg_cmd_sweep,
     "submit a sweep over alpha and beta (--alpha 0.7,0.9 --beta -1:1:0.05), or show sweep ID",
     sweep_flags, NULL},
    {"list", "", 0, RG_CMD_REMOTE, NULL, rg_cmd_list,
     "the jobs, newest first, filtered: a table, JSON or CSV (GET /v1/jobs)", list_flags, NULL},
    {"sweeps", "", 0, RG_CMD_REMOTE, NULL, rg_cmd_sweeps,
     "the sweeps, newest first, filtered: a table, JSON or CSV (GET /v1/sweeps)", sweeps_flags,
     NULL},
    {"find", "", 0, RG_CMD_REMOTE, NULL, rg_cmd_find,
     "the stored curves of jobs with these parameters (GET /v1/curves)", find_flags, NULL},
    {"health", "", 0, RG_CMD_REMOTE, NULL, rg_cmd_health,
     "whether the daemon answers (GET /healthz)", no_flags, NULL},
    {"metrics", "", 0, RG_CMD_REMOTE, NULL, rg_cmd_metrics,
     "the daemon's counters, Prometheus text (GET /metrics)", no_flags, NULL},
    {"figure", "1|2|3|4|map|all", 1, RG_CMD_REMOTE, rg_client_figure, NULL,
     "the paper's figures with gnuplot: GS theory, with a daemon the simulation points too",
     figure_flags, rg_client_figure_help},
    {"reproduce", "", 0, RG_CMD_REMOTE, rg_client_reproduce, NULL,
     "the paper's 19 statements, each with GS, DSMC and MD numbers and a verdict (report.html)",
     reproduce_flags, rg_client_reproduce_help},
    {"version", "", 0, 0, cmd_version, NULL,
     "this build's engine versions as JSON (the Slurm executor checks its nodes with it)",
     no_flags, NULL},
    {"help", "[COMMAND]", -1, 0, cmd_help, NULL, "every command, or one command's flags",
     no_flags, NULL},
    {NULL, NULL, 0, 0, NULL, NULL, NULL, NULL, NULL},
};

/* Runs an API command with the connection of the globals open. */
static int run_api(const rg_cli_command *cmd, const rg_cli_args *a, const rg_client_globals *g)
{
    rg_conn c;
    int ex = rg_client_connect(&c, g->server, g);
    if (ex != RG_EXIT_OK)
        return ex;
    ex = cmd->api(&c, a);
    rg_client_disconnect(&c);
    return ex;
}

int main(int argc, char **argv)
{
    rg_client_globals g = {0};
    int i = rg_cli_parse_globals(argc, argv, &g);
    if (i < 0)
        return RG_EXIT_USAGE;
    if (i >= argc) {
        rg_cli_print_usage(stderr);
        return RG_EXIT_USAGE;
    }
    /* GSL's default handler aborts; the core checks every GSL status itself. */
    gsl_set_error_handler_off();
    const char *name = argv[i];
    if (strcmp(name, "--help") == 0 || strcmp(name, "-h") == 0)
        name = "help";
    const rg_cli_command *cmd = rg_cli_command_named(name);
    if (cmd == NULL) {
        char msg[160];
        snprintf(msg, sizeof msg, "unknown command \"%.80s\"", name);
        return rg_cli_usage_error(NULL, msg, "command");
    }
    rg_cli_args a;
    int ex = rg_cli_parse(cmd, argc - i - 1, argv + i + 1, &a, &g);
    if (ex == RG_EXIT_OK)
        ex = cmd->run ? cmd->run(&a, &g) : run_api(cmd, &a, &g);
    rg_cli_args_free(&a);
    return ex < 0 ? RG_EXIT_OK : ex;
}
