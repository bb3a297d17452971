/* test_store_owner.c — whether a run's owner is alive, against a /proc of the test's
 * making (store_owner_set_proc_root): a live process whose start time cannot be read
 * (hidepid) is alive; one whose start time differs (a reused pid), a zombie, another
 * boot or a process that is gone is not. */
#include "check.h"
#include "store_internal.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char root[64];

static void write_file(const char *rel, const char *text)
{
    char path[256], dir[256];
    snprintf(path, sizeof path, "%s/%s", root, rel);
    snprintf(dir, sizeof dir, "%s", path);
    for (char *p = dir + strlen(root) + 1; (p = strchr(p, '/')); p++) {
        *p = '\0';
        mkdir(dir, 0755);
        *p = '/';
    }
    FILE *f = fopen(path, "w");
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

/* A /proc/PID/stat line: "(name with) spaces" and the given state and start time. */
static void fake_stat(pid_t pid, char state, long long start)
{
    char rel[64], line[512];
    snprintf(rel, sizeof rel, "%d/stat", (int)pid);
    snprintf(line, sizeof line,
             "%d (a (test) name) %c 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 %lld 1 2\n",
             (int)pid, state, start);
    write_file(rel, line);
}

int main(void)
{
    store_owner_t self;
    store_owner_self(&self); /* from the real /proc */
    CHECK(self.start_ticks > 0, "own start time read (%lld)", (long long)self.start_ticks);
    CHECK(store_owner_alive(&self), "this process is alive");

    snprintf(root, sizeof root, "/tmp/hilbench-owner-XXXXXX");
    if (!mkdtemp(root))
        return 1;
    store_owner_set_proc_root(root);

    /* hidepid: the process answers kill(pid, 0) but /proc shows nothing of it */
    store_owner_t o = self;
    o.boot_id[0] = '\0';
    CHECK(store_owner_alive(&o), "alive when its start time cannot be read (hidepid)");
    snprintf(o.boot_id, sizeof o.boot_id, "%s", self.boot_id);
    CHECK(store_owner_alive(&o), "alive when /proc shows neither its start nor the boot");

    fake_stat(getpid(), 'S', (long long)self.start_ticks);
    CHECK(store_owner_alive(&o), "alive with the recorded start time");
    fake_stat(getpid(), 'R', (long long)self.start_ticks + 1);
    CHECK(!store_owner_alive(&o), "gone when the pid has another start time (reused)");
    fake_stat(getpid(), 'Z', (long long)self.start_ticks);
    CHECK(!store_owner_alive(&o), "gone when the pid is a zombie");
    fake_stat(getpid(), 'S', (long long)self.start_ticks);
    write_file("sys/kernel/random/boot_id", "00000000-0000-0000-0000-000000000000\n");
    snprintf(o.boot_id, sizeof o.boot_id, "11111111-1111-1111-1111-111111111111");
    CHECK(!store_owner_alive(&o), "gone when it ran in another boot");

    /* a process that is gone: kill says so, whatever /proc cannot tell */
    pid_t child = fork();
    if (child == 0)
        _exit(0);
    waitpid(child, NULL, 0);
    store_owner_t dead = {.pid = child, .start_ticks = self.start_ticks};
    CHECK(!store_owner_alive(&dead), "gone when the process no longer exists");
    dead.start_ticks = -1;
    CHECK(!store_owner_alive(&dead), "gone with no start time recorded either");

    store_owner_set_proc_root(NULL);
    CHECK(store_owner_alive(&self), "the real /proc again");
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", root);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", root);
    return check_summary();
}
