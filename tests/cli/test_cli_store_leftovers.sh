#!/usr/bin/env bash
# test_cli_store_leftovers.sh — what a store's creation finds beside it, and where it
# makes its files. A new store is built as PATH.new-PID-N and linked into place; a
# process killed meanwhile leaves that half-made store behind. Here: a leftover with
# the very name this process would use (pid 1 in a PID namespace) does not block the
# creation (another name is tried; before: exit 2 "cannot open a2.db as a store: File
# exists", for good); one whose process is gone and that has not been written for 30 s
# is removed, with its -wal and -shm, at the next open that writes, but a fresh one,
# or one whose process lives, stays; one that is a second hard link to the store (a
# kill after the link into place) is removed; a sim killed by -9 mid-creation (a slow
# disk) leaves one that the next sim removes. A --db that is a dangling symlink makes
# the store where the link points (before: exit 2 "no new file can be made in that
# directory"), with its -reserve beside it, not beside the link; one into a read-only
# directory names its target in the error. The new store's
# mode is 0644 less the umask, as SQLite's own (was 0666 less the umask).
. "$(dirname "$0")/lib.sh"

sim() { "$HB" sim --scenario hover --duration 0.2 "$@" >"$T/out" 2>"$T/err"; }
leftovers() { ls "$1" | grep '\.new-' | tr '\n' ' '; }
old() { touch -d '-1 min' "$@"; }
GONE=4194305 # above any default pid_max: no such process

# The name a process with pid 1 uses first, taken.
if unshare -p -f true 2>/dev/null; then
  touch "$T/a2.db.new-1-0"
  unshare -p -f "$HB" sim --scenario hover --duration 0.2 --db "$T/a2.db" >"$T/out" 2>"$T/err"
  rc=$?
  check "pid 1 with a2.db.new-1-0 there: exit 0 (got $rc: $(tail -n 1 "$T/err"))" [ "$rc" -eq 0 ]
  check "the store is made" eq "$(sqlite3 "$T/a2.db" 'SELECT count(*) FROM experiments')" 1
  check "a leftover written just now is left alone" [ -e "$T/a2.db.new-1-0" ]
else
  echo "unshare -p is not allowed here: pid 1's own leftover is not tested"
fi

# Leftovers of a process that is gone: removed once quiet for 30 s, not before.
mkdir "$T/d"
touch "$T/d/s.db.new-$GONE-0" "$T/d/s.db.new-$GONE-0-wal" "$T/d/s.db.new-$GONE-0-shm"
# pid 1 has run since before the file was written (a minute ago): it may be its maker.
touch "$T/d/s.db.new-$GONE-1" "$T/d/s.db.new-1-2" "$T/d/other.db.new-$GONE-0"
old "$T/d/s.db.new-$GONE-0"* "$T/d/s.db.new-1-2" "$T/d/other.db.new-$GONE-0"
sim --db "$T/d/s.db"
rc=$?
check "sim beside leftovers: exit 0 (got $rc: $(tail -n 1 "$T/err"))" [ "$rc" -eq 0 ]
check "a quiet one of a gone process is removed, with its -wal and -shm ($(leftovers "$T/d"))" \
  sh -c "! ls '$T/d' | grep -q '^s\.db\.new-$GONE-0'"
check "one written just now stays" [ -e "$T/d/s.db.new-$GONE-1" ]
check "one of a live process stays" [ -e "$T/d/s.db.new-1-2" ]
# A process that started after the file was written is not its maker (the pid reused).
touch "$T/d/s.db.new-$$-3" && old "$T/d/s.db.new-$$-3"
check "another store's stays" [ -e "$T/d/other.db.new-$GONE-0" ]
# The store there now: an open that writes still clears them.
old "$T/d/s.db.new-$GONE-1"
sim --db "$T/d/s.db"
check "with the store there, the next sim removes it too" [ ! -e "$T/d/s.db.new-$GONE-1" ]
check "and one whose pid is now a process started after it" [ ! -e "$T/d/s.db.new-$$-3" ]
"$HB" list --db "$T/d/s.db" >/dev/null
# A second hard link to the store, though fresh and named for a live process.
ln "$T/d/s.db" "$T/d/s.db.new-$$-7"
sim --db "$T/d/s.db"
rc=$?
check "sim with a second link to its store beside it: exit 0 ($rc)" [ "$rc" -eq 0 ]
check "the second link is removed" [ ! -e "$T/d/s.db.new-$$-7" ]
check "the store has its 3 runs" eq "$(sqlite3 "$T/d/s.db" 'SELECT count(*) FROM experiments')" 3
check "integrity_check ok" eq "$(sqlite3 "$T/d/s.db" 'PRAGMA integrity_check')" ok

# Only the exact names a builder gives (DB.new-PID-N, DB.new-PID-N-XXXXXXXX) and only
# with a half-made store's contents (nothing, or the schema and no runs) are removed:
# before, any DB.new-<digits>-... went, backups and copies with runs too.
mkdir "$T/b"
sim --db "$T/b/h.db" && sim --db "$T/b/h.db"
sqlite3 "$T/b/h.db" 'PRAGMA wal_checkpoint(TRUNCATE)' >/dev/null
echo x >"$T/b/h.db.new-2026-12-13"
cp "$T/b/h.db" "$T/b/h.db.new-1000000-old.bak"
cp "$T/b/h.db" "$T/b/h.db.new-$GONE-5"            # a copy holding runs, named like ours
cp "$T/b/h.db" "$T/b/h.db.new-$GONE-6-0123abcd"   # the schema, no runs: half-made
sqlite3 "$T/b/h.db.new-$GONE-6-0123abcd" 'DELETE FROM samples; DELETE FROM experiments'
echo y >"$T/b/h.db.new-$GONE-7-0123abcdef"         # 10 hex digits: not a name of ours
touch "$T/b/h.db.new-$GONE-8-0123abcd" "$T/b/h.db.new-$GONE-8-0123abcd-wal"
old "$T"/b/h.db.new-*
sim --db "$T/b/h.db"
rc=$?
check "sim beside backup-like names: exit 0 (got $rc: $(tail -n 1 "$T/err"))" [ "$rc" -eq 0 ]
check "h.db.new-2026-12-13 stays" eq "$(cat "$T/b/h.db.new-2026-12-13" 2>&1)" x
check "h.db.new-1000000-old.bak stays, with its 2 runs" \
  eq "$(sqlite3 "$T/b/h.db.new-1000000-old.bak" 'SELECT count(*) FROM experiments' 2>&1)" 2
check "a copy with runs under a name of ours stays, with its 2 runs" \
  eq "$(sqlite3 "$T/b/h.db.new-$GONE-5" 'SELECT count(*) FROM experiments' 2>&1)" 2
check "and is named on stderr ($(grep -c 'holds 2 run' "$T/err"))" grep -q "h.db.new-$GONE-5 is named like a half-made store but holds 2 run" "$T/err"
check "nothing is written beside it ($(ls "$T/b" | tr '\n' ' '))" sh -c "! ls '$T/b' | grep -q '^h\.db\.new-$GONE-5-'"
check "one with 10 hex digits stays" [ -e "$T/b/h.db.new-$GONE-7-0123abcdef" ]
check "a schema without runs, named DB.new-PID-N-XXXXXXXX, is removed" [ ! -e "$T/b/h.db.new-$GONE-6-0123abcd" ]
check "an empty one with its -wal, so named, is removed" \
  sh -c "! ls '$T/b' | grep -q '^h\.db\.new-$GONE-8'"
check "the store has its 3 runs" eq "$(sqlite3 "$T/b/h.db" 'SELECT count(*) FROM experiments')" 3

# kill -9 while the store is being built (every write 1.5 s slow).
HILBENCH_STORE_SLOW_WRITE_MS=1500 "$HB" sim --scenario hover --duration 0.2 --db "$T/k.db" \
  >/dev/null 2>&1 &
RUN=$!
CHILDREN+=("$RUN")
for _ in $(seq 1 50); do ls "$T" | grep -q '^k\.db\.new-' && break; sleep 0.1; done
sleep 0.5
{ kill -9 "$RUN" && wait "$RUN"; } 2>/dev/null
check "killed mid-creation: no store" [ ! -e "$T/k.db" ]
left=$(leftovers "$T")
check "killed mid-creation: its half-made store is left ($left)" sh -c "ls '$T' | grep -q '^k\.db\.new-'"
old "$T"/k.db.new-*
sim --db "$T/k.db"
rc=$?
check "the next sim: exit 0 (got $rc: $(tail -n 1 "$T/err"))" [ "$rc" -eq 0 ]
check "it removed what the killed one left ($(leftovers "$T" | grep -o 'k\.db[^ ]*'))" \
  sh -c "! ls '$T' | grep -q '^k\.db\.new-'"
check "integrity_check ok" eq "$(sqlite3 "$T/k.db" 'PRAGMA integrity_check')" ok

# A dangling symlink, relative and through a second link; and an absolute one.
mkdir -p "$T/l/real" "$T/l/links"
ln -s ../real/target.db "$T/l/links/hop.db"
ln -s hop.db "$T/l/links/link.db"
sim --db "$T/l/links/link.db"
rc=$?
check "--db a dangling symlink: exit 0 (got $rc: $(tail -n 1 "$T/err"))" [ "$rc" -eq 0 ]
check "the store is where it points" eq "$(sqlite3 "$T/l/real/target.db" 'SELECT count(*) FROM experiments')" 1
check "the link is still a link" [ -L "$T/l/links/link.db" ]
check "the -reserve is beside the store" [ -e "$T/l/real/target.db-reserve" ]
check "not beside the link ($(ls "$T/l/links" | tr '\n' ' '))" \
  sh -c "! ls '$T/l/links' | grep -q reserve"
sim --db "$T/l/links/link.db"
check "a second run through the link" eq "$(sqlite3 "$T/l/real/target.db" 'SELECT count(*) FROM experiments')" 2
sim --db "$T/l/real/e.db" && rm "$T/l/real/e.db-reserve" && ln -s real/e.db "$T/l/e.db"
sim --db "$T/l/e.db"
check "a symlink to a store: its -reserve beside the store" [ -e "$T/l/real/e.db-reserve" ]
check "not beside the link" [ ! -e "$T/l/e.db-reserve" ]
ln -s "$T/l/real/abs.db" "$T/l/abs.db"
sim --db "$T/l/abs.db"
check "an absolute dangling symlink: the store where it points" [ -s "$T/l/real/abs.db" ]
ln -s loop1.db "$T/l/loop2.db" && ln -s loop2.db "$T/l/loop1.db"
sim --db "$T/l/loop1.db"
rc=$?
check "a symlink loop: exit 2 (got $rc)" [ "$rc" -eq 2 ]
check "said so ($(tail -n 1 "$T/err"))" grep -q "loop1.db.*symbolic links" "$T/err"

# A symlink into a directory where no file can be made: the error names the target,
# where the store was to be made (before: "cannot open l.db as a store: Permission
# denied", the link's name only). Root ignores the mode: then as nobody.
as_user() { if [ "$(id -u)" -eq 0 ]; then setpriv --reuid=65534 --regid=65534 --clear-groups -- "$@"; else "$@"; fi; }
chmod 711 "$T" && mkdir -p "$T/p/ro" && chmod 755 "$T/p" && chmod 555 "$T/p/ro"
ln -s ro/x.db "$T/p/l.db"
if as_user true 2>/dev/null; then
  (cd "$T/p" && as_user "$HB" sim --scenario hover --duration 0.2 --db l.db >"$T/out" 2>"$T/err")
  rc=$?
  check "a symlink into a read-only directory: exit 2 (got $rc)" [ "$rc" -eq 2 ]
  check "names the target ($(tail -n 1 "$T/err"))" \
    grep -qx "hilbench: cannot make the store at ro/x.db (the target of l.db): its directory ro is read-only (Permission denied)" "$T/err"
  check "nothing made in it" [ -z "$(ls -A "$T/p/ro")" ]
else
  echo "cannot run as another user here: the read-only target is not tested"
fi
chmod 700 "$T"

# The new store's mode.
(umask 000 && sim --db "$T/m.db")
check "made with umask 000: mode 644 ($(stat -c %a "$T/m.db"))" eq "$(stat -c %a "$T/m.db")" 644
(umask 077 && sim --db "$T/m2.db")
check "made with umask 077: mode 600 ($(stat -c %a "$T/m2.db"))" eq "$(stat -c %a "$T/m2.db")" 600
summary
