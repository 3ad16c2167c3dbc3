#!/usr/bin/env bash
# Relabelling throughput of the executors on this machine: one plan of four objects x 2000
# candidates (relabelling only; each run builds its objects too, in its own store), run by the
# local executor (rayon over every core) and by Ray with 1 and 2 single-core workers. Prints a
# table of wall time and trials/s. Usage: tools/cluster/throughput.sh NGDF_BINARY [CANDIDATES]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ngdf="$(realpath "$1")"
candidates="${2:-2000}"
bin="$(scripts/setup-ray.sh)"
work="$(mktemp -d /tmp/ngdf-throughput.XXXXXX)"
export RAY_AUTH_TOKEN="$(python3 -c 'import secrets; print(secrets.token_hex(32))')"
trap '"$bin/ray" stop --force >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
cat > "$work/jobs.toml" <<TOML
seed = 0
candidates = $candidates
[[objects]]
family = "bottle"
seeds = [20, 21]
[[objects]]
family = "bowl"
seeds = [20]
[[objects]]
family = "mug"
seeds = [20]
TOML
trials=$((4 * candidates))
rows=()
run() {  # name, command...
  local name=$1; shift
  "$ngdf" jobs plan "$work/jobs.toml" --out "$work/$name" >/dev/null
  local t0=$(date +%s.%N)
  "$@" "$work/$name" >/dev/null 2>&1
  local t1=$(date +%s.%N)
  "$ngdf" jobs merge "$work/$name" >/dev/null
  rows+=("$(python3 -c "w=$t1-$t0; print(f'| $name | {w:.1f} | {$trials/w:.1f} |')")")
}
run local "$ngdf" jobs run
for workers in 1 2; do
  "$bin/ray" start --head --num-cpus "$workers" --include-dashboard false --disable-usage-stats >/dev/null 2>&1
  run "ray-$workers" "$bin/python" tools/cluster/ray_run.py --ngdf "$ngdf"
  "$bin/ray" stop --force >/dev/null 2>&1
done
for n in local ray-1 ray-2; do cmp "$work/local/merged/grasps.parquet" "$work/$n/merged/grasps.parquet"; done
echo "4 objects x $candidates candidates = $trials trials, objects built in each run; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
echo "| executor | wall (s) | trials/s |"
echo "|---|---|---|"
printf '%s\n' "${rows[@]}"
