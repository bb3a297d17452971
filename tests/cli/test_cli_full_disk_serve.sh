#!/usr/bin/env bash
# test_cli_full_disk_serve.sh — two boards on a full disk under `serve`: no run this
# process ran is ever shown queued or running once its runner is done with it.
# On a 3 MiB tmpfs (where this may mount one):
# A. the two-board case as it comes: a lockstep hover on `none` fills the disk and ends
#    `aborted` (disk full) with the ballast, while a run on `virtual` sets up; whatever
#    the virtual run meets, GET shows both ended, and once room is made the store has
#    no row queued or running;
# B. the same with the outcome pinned: a reader holds a snapshot (the WAL can only
#    grow), the ballast is already gone (another run's end took it) and the disk fills
#    before the virtual run starts: neither its start nor its end can be stored. GET,
#    the list and the live stream show it `failed` ("could not start: disk full …
#    (not stored yet: …)"), stop answers its end, DELETE says the disk is full (507), a
#    new run is refused 507 "disk full: no room for a new run" without Retry-After, and
#    once there is room the next read stores the end and the row can be deleted.
. "$(dirname "$0")/lib.sh"

M=$T/m
if ! mount_small_disk "$M" "the two-board full disk"; then
  summary
  exit
fi
trap 'exec 7>&- 2>/dev/null; cleanup; umount -l "$M"' EXIT
q() { sqlite3 -cmd ".dbconfig no_ckpt_on_close on" "$DB" "$@" | sed 1d; }
stuck() { q "SELECT count(*) FROM experiments WHERE status IN ('queued', 'running')"; }
start_serve() { # DB: serve --board virtual on it (a 2 s priming: a lockstep set-up of ~5 s)
  DB=$1
  port=$((20000 + RANDOM % 20000))
  URL=http://127.0.0.1:$port/api/experiments
  HILBENCH_PRIME_S=2 "$HB" serve --listen "127.0.0.1:$port" --board virtual --db "$DB" \
    >"$T/serve.out" 2>&1 &
  SERVE=$!
  CHILDREN+=("$SERVE")
  wait_serving "$SERVE" "$T/serve.out"
  check "serve starts ($(head -c 300 "$T/serve.out"))" grep -q "http://" "$T/serve.out"
}
stop_serve() {
  kill -INT "$SERVE" 2>/dev/null
  for _ in $(seq 1 100); do kill -0 "$SERVE" 2>/dev/null || break; sleep 0.1; done
  kill -9 "$SERVE" 2>/dev/null
  wait "$SERVE" 2>/dev/null
}
post() { # BODY: prints the HTTP code, the answer in $T/post, its headers in $T/post.h
  curl -s -m 10 -o "$T/post" -D "$T/post.h" -w '%{http_code}' -H 'Content-Type: application/json' \
    -X POST -d "$1" "$URL"
}
send() { # METHOD PATH: prints the HTTP code, the answer in $T/ans
  curl -s -m 5 -o "$T/ans" -w '%{http_code}' -H 'Content-Type: application/json' -X "$1" "$URL$2"
}
jget() { # ID KEY: a field of GET /api/experiments/ID
  curl -s -m 5 "$URL/$1" | python3 -c "import json,sys; v=json.load(sys.stdin).get('$2'); print('' if v is None else v)"
}
final() { case "$(jget "$1" status)" in done|aborted|failed|interrupted) return 0;; esac; return 1; }
wait_final() { # ID: up to 30 s
  local end=$((SECONDS + 30))
  while [ $SECONDS -lt $end ]; do final "$1" && return 0; sleep 0.1; done
  return 1
}

# ---- A. two boards as it comes ----
mkdir -p "$M/a"
dd if=/dev/zero of="$M/other" bs=64k count=16 >/dev/null 2>&1 # 1 MiB, freed later
start_serve "$M/a/f.db"
code=$(post '{"scenario":"hover","board":"virtual","duration_s":300}')
check "A: the virtual run is accepted (got $code)" eq "$code" 201
code=$(post '{"scenario":"hover","board":"none","duration_s":300}')
check "A: the none run is accepted (got $code)" eq "$code" 201
check "A: the none run ends" wait_final 2
check "A: aborted: disk full ($(jget 2 status): $(jget 2 reason))" \
  grep -q "^aborted: .*disk full" <<<"$(jget 2 status): $(jget 2 reason)"
dd if=/dev/zero of="$M/filler" bs=4k >/dev/null 2>&1
check "A: the virtual run ends too, as GET shows ($(jget 1 status): $(jget 1 reason))" wait_final 1
check "A: and is not in line" eq "$(jget 1 place)" ""
rm -f "$M/filler" "$M/other"
jget 1 status >/dev/null
stop_serve
check "A: with room again, after serve stops, no row is queued or running ($(q \
  'SELECT id, status, reason FROM experiments' | tr '\n' ' '))" eq "$(stuck)" 0
rm -rf "$M/a" # room for B

# ---- B. the virtual run can store neither its start nor its end ----
start_serve "$M/f.db"
# A reader with a snapshot open: the WAL can only grow while it stays.
mkfifo "$T/reader"
sqlite3 "$DB" <"$T/reader" >/dev/null 2>&1 &
CHILDREN+=("$!")
exec 7>"$T/reader"
echo "BEGIN; SELECT count(*) FROM experiments;" >&7
code=$(post '{"scenario":"hover","board":"virtual","duration_s":300}')
check "the virtual run is accepted (got $code)" eq "$code" 201
VIRT=$(python3 -c "import json; print(json.load(open('$T/post'))['id'])")
# Another run's end took the ballast, and something else takes what room is left.
rm -f "$DB-reserve"
dd if=/dev/zero of="$M/filler" bs=4k >/dev/null 2>&1
check "the virtual run ends" wait_final "$VIRT"
st=$(jget "$VIRT" status) why=$(jget "$VIRT" reason)
check "GET shows the virtual run failed, not queued (got $st: $why)" eq "$st" failed
check "with why: could not start, disk full, not stored yet ($why)" \
  grep -q "could not start: disk full.*(not stored yet: disk full" <<<"$why"
check "and no place in line" eq "$(jget "$VIRT" place)" ""
check "the store itself still says queued (the end is held in memory)" \
  eq "$(q "SELECT status FROM experiments WHERE id = $VIRT")" queued
curl -s -m 5 -N "$URL/$VIRT/live" >"$T/live" 2>/dev/null
check "the live stream ends with failed ($(head -c 300 "$T/live"))" \
  grep -q '"status": *"failed"' <(grep -A1 '^event: end' "$T/live")
curl -s -m 5 "$URL?limit=10" >"$T/list"
check "the list shows it failed" python3 -c "
import json,sys
e=[x for x in json.load(open('$T/list'))['experiments'] if x['id']==$VIRT][0]
sys.exit(e['status']!='failed')"

code=$(post '{"scenario":"hover","board":"none","duration_s":10}')
check "a new run on the full disk: 507 (got $code: $(cat "$T/post"))" eq "$code" 507
check "saying disk full: no room for a new run" grep -q "disk full: no room for a new run" "$T/post"
check "without a Retry-After" bash -c "! grep -qi '^retry-after' '$T/post.h'"

code=$(send POST "/$VIRT/stop")
check "stop answers 200 with its end (got $code: $(cat "$T/ans"))" eq "$code" 200
check "stop says failed" grep -q '"status": *"failed"' "$T/ans"
code=$(send DELETE "/$VIRT")
check "DELETE on the full disk: 507, not 'stop it first' (got $code: $(cat "$T/ans"))" eq "$code" 507

# Room again: the reader goes, the filler too; the next read stores the end.
exec 7>&-
rm -f "$M/filler"
sleep 1.2
jget "$VIRT" status >/dev/null
check "once there is room the store has it failed" \
  eq "$(q "SELECT status FROM experiments WHERE id = $VIRT")" failed
why=$(jget "$VIRT" reason)
check "and GET no longer says not stored ($why)" bash -c "! grep -q 'not stored yet' <<<'$why'"
check "no row is queued or running" eq "$(stuck)" 0
code=$(send DELETE "/$VIRT")
check "DELETE then works (got $code: $(cat "$T/ans"))" eq "$code" 200
stop_serve
check "integrity_check ok" eq "$(q 'PRAGMA integrity_check')" ok
summary
