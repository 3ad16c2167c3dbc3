#!/usr/bin/env bash
# Our shaking labels against the PyBullet reference on the three families:
#   tools/pybullet_reference/agreement.sh [COUNT] [TRIAL] [SEEDS] [IMPORTED]
# COUNT candidates per object (default 400), TRIAL as `ngdf grasps relabel --trial` takes it
# (default: default), SEEDS the family seeds (default "0"), IMPORTED family:seed pairs (e.g.
# "mug:5 bottle:7") whose meshes go through `ngdf object import` as a scanned file would (in
# millimetres, off-centre, with a glued sliver: as_scanned.py). Objects, candidates and the
# reference labels are cached under runs/reference/ (the reference depends only on them);
# our labels go to runs/reference/ours/<TRIAL's hash>/. Prints the agreement table (compare.py).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
count="${1:-400}"
trial="${2:-default}"
seeds="${3:-0}"
imported="${4:-}"
venv="${NGDF_PYBULLET_VENV:-$HOME/.cache/ngdf/pybullet-venv}"
[[ -x "$venv/bin/python" ]] || scripts/setup-pybullet.sh >&2
cargo build --release --locked --bin ngdf >&2
ngdf=target/release/ngdf
[[ -n "${CARGO_TARGET_DIR:-}" ]] && ngdf="$CARGO_TARGET_DIR/release/ngdf"
root=runs/reference
tag=$( (printf "%s" "$trial"; sha256sum < "$ngdf") | sha256sum | cut -c1-12)  # a new binary relabels anew
args=()
# Labels the object in folder $1 (named $2, candidates from seed $3) both ways and queues the pair for the
# comparison. Ours on one thread, so the log's trials/s is per core.
label_both() {
  local obj="$1" name="$2" seed="$3"
  local ours="$root/ours/$tag/${name}_n${count}" ref="$root/pybullet/${name}_n${count}.csv"
  if [[ ! -f "$ours/manifest.json" ]]; then
    mkdir -p "$(dirname "$ours")"
    "$ngdf" grasps relabel "$obj" --count "$count" --seed "$seed" --trial "$trial" --threads 1 --out "$ours" \
      > "$ours.log" 2>&1 || { cat "$ours.log" >&2; exit 1; }
  fi
  [[ -f "$ref" ]] || "$venv/bin/python" tools/pybullet_reference/shake.py --object "$obj" --grasps "$ours" --out "$ref"
  args+=("$name" "$ours" "$ref")
}
made() {
  local obj="$root/objects/$1_$2"
  [[ -f "$obj/manifest.json" ]] || "$ngdf" object make --family "$1" --seed "$2" --out "$obj" >&2
}
for family in bottle bowl mug; do
  for seed in $seeds; do
    made "$family" "$seed"
    label_both "$root/objects/${family}_${seed}" "${family}_${seed}" "$seed"
  done
done
for spec in $imported; do
  family="${spec%%:*}"; seed="${spec##*:}"
  made "$family" "$seed"
  name="imported_${family}_${seed}"
  obj="$root/objects/$name"
  if [[ ! -f "$obj/manifest.json" ]]; then
    "$venv/bin/python" tools/pybullet_reference/as_scanned.py "$root/objects/${family}_${seed}" "$root/$name.obj"
    "$ngdf" object import "$root/$name.obj" --scale 0.001 --out "$obj" >&2
  fi
  label_both "$obj" "$name" "$seed"
done
echo "trial: $trial ($tag)"
for ((k = 0; k < ${#args[@]}; k += 3)); do
  echo "ngdf, ${args[k]}: $(grep -ho '[0-9]* trials run in [0-9.]* s ([0-9]* trials/s)' "${args[k+1]}.log" 2>/dev/null || echo 'labels from an earlier run')"
done
"$venv/bin/python" tools/pybullet_reference/compare.py "${args[@]}"
