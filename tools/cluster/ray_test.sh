#!/usr/bin/env bash
# The Ray executor against the local one, with faults (run by scripts/test.sh):
#  1. a plan of three objects (two family members and an imported mesh), relabelling, a
#     training set and a small field each, run by the local executor (every core) and merged;
#  2. a local Ray head (2 CPUs); the same plan in another folder through tools/cluster/ray_run.py
#     with no retries, shard 0 killed mid-way (SIGKILL once its first chunk is on disk) and
#     shard 2 made to fail (its mesh edited after planning): the merge must refuse, naming both;
#  3. the mesh restored and the driver run again with retries, shard 2 killed mid-way once more
#     (Ray retries it): the merge must succeed and its bytes equal the local executor's;
#  4. the cluster stopped.
# Usage: tools/cluster/ray_test.sh NGDF_BINARY
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ngdf="$(realpath "$1")"
bin="$(scripts/setup-ray.sh)"
work="$(mktemp -d /tmp/ngdf-ray-test.XXXXXX)"
export RAY_AUTH_TOKEN="$(python3 -c 'import secrets; print(secrets.token_hex(32))')"
stop_ray() { "$bin/ray" stop --force >/dev/null 2>&1 || true; }
trap 'stop_ray; rm -rf "$work"' EXIT
fail() { echo "ray_test: FAILED: $*" >&2; exit 1; }

"$ngdf" object make --family mug --seed 9 --out "$work/source" >/dev/null
cp "$work/source/mesh.obj" "$work/cup.obj"
cat > "$work/jobs.toml" <<TOML
seed = 0
candidates = 600
positives = ["filtered"]
[[objects]]
family = "bottle"
seeds = [3]
[[objects]]
family = "bowl"
seeds = [3]
[[objects]]
mesh = "$work/cup.obj"
[dataset]
queries = 5000
views = 2
near_fraction = 0.5
eval_queries = 10
[train]
layers = 4
hidden = 128
epochs = 2
epoch_samples = 40000
batch = 256
lr = 1e-3
lr_final_fraction = 0.1
warmup_steps = 50
TOML

echo "== ray_test: local executor (every core)"
"$ngdf" jobs plan "$work/jobs.toml" --out "$work/local" >/dev/null
"$ngdf" jobs run "$work/local"
"$ngdf" jobs merge "$work/local"

echo "== ray_test: Ray head"
"$bin/ray" start --head --num-cpus 2 --include-dashboard false --disable-usage-stats >/dev/null 2>&1 \
  || fail "ray start --head"
"$ngdf" jobs plan "$work/jobs.toml" --out "$work/ray" >/dev/null

# Kills the running `ngdf jobs shard` of shard $1 once its relabelling has a chunk on disk.
kill_mid_way() {
  local index=$1 name=$2
  for _ in $(seq 1 600); do
    if compgen -G "$work/ray/store/grasps/${name}_*/chunks/*.parquet" >/dev/null; then
      pkill -KILL -f "jobs shard $work/ray --index $index" && { echo "ray_test: killed shard $index mid-way"; return 0; }
    fi
    sleep 0.1
  done
  fail "shard $index never wrote a chunk to kill it after"
}

echo "== ray_test: faults (no retries): shard 0 killed, shard 2's input edited"
echo "# edited after planning" >> "$work/cup.obj"
"$bin/python" tools/cluster/ray_run.py "$work/ray" --ngdf "$ngdf" --retries 0 &
driver=$!
kill_mid_way 0 bottle_3
if wait $driver; then fail "the driver succeeded with a killed and a failed shard"; fi
if "$ngdf" jobs merge "$work/ray" > "$work/merge.out" 2>&1; then fail "the merge accepted unfinished shards"; fi
cat "$work/merge.out"
grep -q "shard 0 (bottle_3): no receipt" "$work/merge.out" || fail "the merge did not name the killed shard"
grep -q "shard 2 (cup): failed: .*changed since the plan" "$work/merge.out" || fail "the merge did not name the failed shard's error"
[[ ! -e "$work/ray/merged/merged.json" ]] || fail "a refused merge wrote its manifest"

echo "== ray_test: rerun with retries, shard 2 killed mid-way (Ray retries it)"
cp "$work/source/mesh.obj" "$work/cup.obj"
"$bin/python" tools/cluster/ray_run.py "$work/ray" --ngdf "$ngdf" --retries 2 &
driver=$!
kill_mid_way 2 cup
wait $driver || fail "the rerun did not complete"
[[ $(grep -c "^== attempt" "$work/ray/logs/shard-2.stderr") -ge 3 ]] || fail "shard 2 was not retried by Ray"
"$ngdf" jobs merge "$work/ray"
for f in grasps.parquet merged.json; do
  cmp "$work/local/merged/$f" "$work/ray/merged/$f" || fail "merged/$f differs between Ray and the local executor"
done
echo "ray_test: passed (Ray's merge is byte-identical to the local executor's)"
