/* slurm_cmd.c — the Slurm executor's commands (sbatch, squeue, scancel, the worker): each one
 * through posix_spawn with its arguments one by one (no shell), with a deadline. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "buf.h"
#include "slurm_internal.h"

extern char **environ;

#define CMD_TIMEOUT 60.0             /* seconds a Slurm command may take before it is killed */
#define CMD_OUTPUT_MAX (8u << 20)    /* bytes of a command's output kept */

int rg_slurm_run(char *const argv[], char **out)
{
    *out = NULL;
    int fd[2];
    if (pipe(fd) != 0)
        return -1;
    fcntl(fd[0], F_SETFD, FD_CLOEXEC);
    posix_spawn_file_actions_t fa;
    posix_spawnattr_t at;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 1);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 2);
    posix_spawn_file_actions_addclose(&fa, fd[1]);
    posix_spawnattr_init(&at);
    /* The daemon blocks SIGTERM/SIGINT for sigwait and ignores SIGPIPE: not the child. */
    sigset_t none, def;
    sigemptyset(&none);
    sigemptyset(&def);
    sigaddset(&def, SIGPIPE);
    posix_spawnattr_setsigmask(&at, &none);
    posix_spawnattr_setsigdefault(&at, &def);
    posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    pid_t pid;
    int e = posix_spawnp(&pid, argv[0], &fa, &at, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&at);
    close(fd[1]);
    if (e != 0) {
        close(fd[0]);
        rg_log("slurm: cannot run %s: %s", argv[0], strerror(e));
        return -1;
    }
    rg_buf b;
    rg_buf_init(&b, CMD_OUTPUT_MAX);
    double deadline = rg_now() + CMD_TIMEOUT;
    int killed = 0;
    for (;;) {
        double left = deadline - rg_now();
        if (left <= 0.0) {
            kill(pid, SIGKILL);
            killed = 1;
            break;
        }
        struct pollfd p = {fd[0], POLLIN, 0};
        int n = poll(&p, 1, (int)(left * 1000.0) + 1);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            continue;
        char chunk[4096];
        ssize_t r = read(fd[0], chunk, sizeof chunk);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        if (!b.overflow)
            rg_buf_add(&b, chunk, (size_t)r); /* past the cap: read on, keep nothing more */
    }
    close(fd[0]);
    int st = 0;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR)
        ;
    *out = rg_buf_take(&b);
    if (killed) {
        rg_log("slurm: %s took over %.0f s and was killed", argv[0], CMD_TIMEOUT);
        return -1;
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* The first line of a command's output, for the log. */
const char *rg_slurm_first_line(const char *s, char *buf, size_t size)
{
    snprintf(buf, size, "%s", s ? s : "");
    buf[strcspn(buf, "\n")] = '\0';
    return buf;
}
