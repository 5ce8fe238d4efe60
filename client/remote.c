/* remote.c — the HTTP client commands (stub until the daemon lands). */
#include "client.h"

int rg_client_remote(int argc, char **argv)
{
    (void)argc;
    rg_client_print_error("usage", "unknown command (the HTTP client is not built yet)", argv[0]);
    return RG_EXIT_USAGE;
}
