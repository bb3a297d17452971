/* link_busy.c — is a serial port already someone else's? Readers that take no lock.
 *
 * flock and TIOCEXCL only stop programs that ask for them; pyserial, screen, cat and
 * Mission Planner ask for neither, and two readers on one port split its stream
 * between them. So, once the port is claimed, two more checks: a UUCP lock file
 * (/run/lock/LCK..NAME, also /var/lock; minicom, ModemManager and others write one)
 * naming a live process other than us, and any other process with the device itself
 * open, found in /proc/PID/fd (our own processes; root sees all). A process that also
 * holds the pty's master is the other end of the wire, not a reader: the virtual board
 * (and socat) keep the slave open so that the master never reads EIO, and read the
 * master. The error names the holder: "port busy: PATH is held by PID N (comm)". */
#include "link_internal.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#define PTMX_MAJOR 5
#define PTMX_MINOR 2
#define PTY_SLAVE_MAJOR_FIRST 136 /* UNIX98 pty slaves: majors 136..143 */
#define PTY_SLAVE_MAJOR_LAST 143

static void process_name(pid_t pid, char *out, size_t cap)
{
    char path[64];
    snprintf(path, sizeof path, "/proc/%d/comm", (int)pid);
    FILE *f = fopen(path, "re");
    if (!f || !fgets(out, (int)cap, f))
        snprintf(out, cap, "?");
    out[strcspn(out, "\n")] = '\0';
    if (f)
        fclose(f);
}

/* A zombie (or a dying process) answers kill(pid, 0) but holds no port: its state in
 * /proc/PID/stat (after the comm, which may hold ')') says so. */
static bool process_exited(pid_t pid)
{
    char path[64], buf[512];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "re");
    size_t n = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
    if (f)
        fclose(f);
    buf[n] = '\0';
    const char *end = strrchr(buf, ')');
    return end && end[1] == ' ' && (end[2] == 'Z' || end[2] == 'X');
}

static bool process_alive(pid_t pid)
{
    return pid > 0 && (kill(pid, 0) == 0 || errno == EPERM) && !process_exited(pid);
}

static void busy_error(link_error_t *err, const char *path, pid_t pid, const char *how)
{
    char comm[64];
    process_name(pid, comm, sizeof comm);
    link_set_error(NULL, err, LINK_ERR_BUSY,
                   "port busy: %s is held by PID %d (%s)%s: close that program first (two "
                   "readers on one port split its stream)", path, (int)pid, comm, how);
}

/* The pid in a UUCP lock file (ASCII, or the old 4-byte binary form), or 0. */
static pid_t lock_file_pid(const char *file)
{
    int fd = open(file, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0)
        return 0;
    char buf[32] = "";
    ssize_t n = read(fd, buf, sizeof buf - 1);
    close(fd);
    if (n <= 0)
        return 0;
    long pid = 0;
    if (n == 4 && !isdigit((unsigned char)buf[0]) && buf[0] != ' ') {
        int32_t bin;
        memcpy(&bin, buf, sizeof bin);
        pid = bin;
    } else {
        buf[n] = '\0';
        pid = strtol(buf, NULL, 10);
    }
    return pid > 0 && pid < 1L << 30 ? (pid_t)pid : 0;
}

/* A live lock file for the device real (/dev/ttyUSB0: LCK..ttyUSB0; /dev/pts/3:
 * LCK..pts_3 as lockdev names it, and LCK..3): its pid, or 0. */
static pid_t uucp_lock_holder(const char *real, char *file, size_t cap)
{
    static const char *const dirs[] = { "/run/lock", "/var/lock" };
    char names[2][256];
    const char *base = strrchr(real, '/') ? strrchr(real, '/') + 1 : real;
    const char *rel = strncmp(real, "/dev/", 5) == 0 ? real + 5 : base;
    snprintf(names[0], sizeof names[0], "%s", base);
    snprintf(names[1], sizeof names[1], "%s", rel);
    for (char *c = names[1]; *c; c++)
        if (*c == '/')
            *c = '_';
    for (size_t d = 0; d < sizeof dirs / sizeof dirs[0]; d++)
        for (int k = 0; k < 2; k++) {
            if (snprintf(file, cap, "%s/LCK..%s", dirs[d], names[k]) >= (int)cap)
                continue; /* no lock file has a name that long */
            pid_t pid = lock_file_pid(file);
            if (pid && pid != getpid() && process_alive(pid))
                return pid;
        }
    return 0;
}

/* The index of the pty whose master fd is /proc/PID/fd/NAME, or -1 (fdinfo's
 * tty-index line). */
static int master_index(pid_t pid, const char *name)
{
    char path[300], line[128];
    snprintf(path, sizeof path, "/proc/%d/fdinfo/%s", (int)pid, name);
    FILE *f = fopen(path, "re");
    int index = -1;
    while (f && fgets(line, sizeof line, f))
        if (sscanf(line, "tty-index: %d", &index) == 1)
            break;
    if (f)
        fclose(f);
    return index;
}

typedef struct {
    bool opens_device;    /* an fd on the device */
    bool holds_master;    /* an fd on the master of the same pty */
} opener_t;

/* What process pid has open of the device rdev (pty_index: its pty's index, or -1). */
static opener_t scan_process(pid_t pid, dev_t rdev, int pty_index)
{
    opener_t o = { false, false };
    char dir_path[64];
    snprintf(dir_path, sizeof dir_path, "/proc/%d/fd", (int)pid);
    DIR *dir = opendir(dir_path); /* another user's, unless we are root: not ours to see */
    struct dirent *e;
    while (dir && (e = readdir(dir))) {
        char fd_path[330];
        struct stat st;
        if (e->d_name[0] == '.')
            continue;
        snprintf(fd_path, sizeof fd_path, "%s/%s", dir_path, e->d_name);
        if (stat(fd_path, &st) != 0 || !S_ISCHR(st.st_mode))
            continue;
        if (st.st_rdev == rdev)
            o.opens_device = true;
        else if (pty_index >= 0 && major(st.st_rdev) == PTMX_MAJOR &&
                 minor(st.st_rdev) == PTMX_MINOR && master_index(pid, e->d_name) == pty_index)
            o.holds_master = true;
    }
    if (dir)
        closedir(dir);
    return o;
}

static pid_t parent_of(pid_t pid)
{
    char path[64], line[128];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    long ppid = 0;
    while (f && fgets(line, sizeof line, f))
        if (sscanf(line, "PPid: %ld", &ppid) == 1)
            break;
    if (f)
        fclose(f);
    return (pid_t)ppid;
}

/* Whether pid's parent, or theirs (a few levels up), holds the pty's master: a bridge's
 * own child (socat PTY,... EXEC:cmd hands the slave to cmd) is the pty's other side,
 * not a second reader. */
static bool ancestor_holds_master(pid_t pid, dev_t rdev, int pty_index)
{
    for (int depth = 0; depth < 8; depth++) {
        pid = parent_of(pid);
        if (pid <= 1)
            return false;
        if (scan_process(pid, rdev, pty_index).holds_master)
            return true;
    }
    return false;
}

/* Another process with rdev open (not counting a pty's own master holder, or its
 * children), or 0. */
static pid_t other_opener(dev_t rdev)
{
    unsigned maj = major(rdev);
    int pty_index = maj >= PTY_SLAVE_MAJOR_FIRST && maj <= PTY_SLAVE_MAJOR_LAST
                        ? (int)((maj - PTY_SLAVE_MAJOR_FIRST) * 256 + minor(rdev))
                        : -1;
    DIR *proc = opendir("/proc");
    struct dirent *e;
    pid_t found = 0, self = getpid();
    while (proc && !found && (e = readdir(proc))) {
        char *end;
        long pid = strtol(e->d_name, &end, 10);
        if (*end || pid <= 0 || pid == self)
            continue;
        opener_t o = scan_process((pid_t)pid, rdev, pty_index);
        if (o.opens_device && !o.holds_master &&
            !(pty_index >= 0 && ancestor_holds_master((pid_t)pid, rdev, pty_index)))
            found = (pid_t)pid;
    }
    if (proc)
        closedir(proc);
    return found;
}

int link_check_other_openers(int fd, const char *path, const char *real, link_error_t *err)
{
    struct stat st;
    char file[320];
    if (fstat(fd, &st) != 0)
        return 0; /* nothing to compare with: the claim stands */
    pid_t pid = uucp_lock_holder(real, file, sizeof file);
    if (pid) {
        char how[360];
        snprintf(how, sizeof how, ", its lock file %s", file);
        busy_error(err, path, pid, how);
        return -1;
    }
    pid = other_opener(st.st_rdev);
    if (pid) {
        busy_error(err, path, pid, ", which has it open");
        return -1;
    }
    return 0;
}
