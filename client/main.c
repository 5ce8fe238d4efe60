/* main.c — `roughgas`: run a job locally, or talk to roughgasd over HTTP. */
#include <gsl/gsl_errno.h>
#include <stdio.h>
#include <string.h>

#include "client.h"

static void usage(FILE *f)
{
    fputs("usage: roughgas run --local -           job JSON on stdin, result JSON on stdout\n"
          "       roughgas run --local --kind theory|dsmc --alpha A --beta B [--name value …]\n"
          "                [--curves csv|json]     print only the curves (CSV for gnuplot)\n"
          "       roughgas figure 1|2|3|4|all [--out DIR] [--format png|svg|pdf] [--width PX]\n"
          "                [--height PX]           the paper's figures with gnuplot: GS theory, and\n"
          "                [--particles N] [--replicas R] [--collisions N_MAX] [--md]\n"
          "                                        with a daemon (--server) the DSMC (and MD) points\n",
          f);
    rg_client_remote_usage(f);
}

int main(int argc, char **argv)
{
    /* Global options before the command: --server URL, --token T, --verbose. */
    rg_client_globals g = {NULL, NULL, 0};
    int i = 1;
    for (; i < argc; i++) {
        if (strcmp(argv[i], "--verbose") == 0)
            g.verbose = 1;
        else if (i + 1 < argc && strcmp(argv[i], "--server") == 0)
            g.server = argv[++i];
        else if (i + 1 < argc && strcmp(argv[i], "--token") == 0)
            g.token = argv[++i];
        else
            break;
    }
    if (i >= argc) {
        usage(stderr);
        return RG_EXIT_USAGE;
    }
    /* GSL's default handler aborts; the core checks every GSL status itself. */
    gsl_set_error_handler_off();
    const char *cmd = argv[i];
    if (strcmp(cmd, "help") == 0 || strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0) {
        usage(stdout);
        return RG_EXIT_OK;
    }
    if (strcmp(cmd, "version") == 0)
        return rg_client_version();
    if (strcmp(cmd, "run") == 0)
        return rg_client_run_local(argc - i - 1, argv + i + 1);
    if (strcmp(cmd, "figure") == 0)
        return rg_client_figure(argc - i - 1, argv + i + 1, &g);
    return rg_client_remote(argc - i, argv + i, &g);
}
