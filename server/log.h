/* log.h — the daemon's log lines and its clock, one home for both (the store, the workers and the
 * HTTP front all stamp and log with these). */
#ifndef RG_LOG_H
#define RG_LOG_H

/* One line on stderr, "2026-12-17T12:00:00.000Z roughgasd …", written in one call so that the
 * lines of concurrent threads do not mix. */
void rg_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Wall-clock time in Unix seconds (CLOCK_REALTIME): what the store records (created_at,
 * started_at, finished_at) and what clients compare with. */
double rg_now(void);

#endif
