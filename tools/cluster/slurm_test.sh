#!/usr/bin/env bash
# The Slurm executor on a single-node Slurm from Debian's packages (run by scripts/test.sh):
# a plan of two objects run by the local executor and merged; the same plan in another folder
# through the script of `ngdf jobs slurm` (`sbatch --wait`), merged; the bytes compared. The
# daemons (munged, slurmctld, slurmd) run from a private config on ports 16817-16818 and are
# stopped at the end. Needs root to install slurm-wlm where it is missing.
# Usage: tools/cluster/slurm_test.sh NGDF_BINARY
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ngdf="$(realpath "$1")"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  if [[ $(id -u) -ne 0 ]]; then
    echo "slurm_test: slurm-wlm is not installed and this user cannot install it" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q slurm-wlm >/dev/null 2>&1 || { apt-get update -q >/dev/null && apt-get install -y -q slurm-wlm >/dev/null; }
fi
work="$(mktemp -d /tmp/ngdf-slurm-test.XXXXXX)"
fail() { echo "slurm_test: FAILED: $*" >&2; [[ -f "$work/slurmctld.log" ]] && tail -20 "$work/slurmctld.log" >&2; exit 1; }
node="$(hostname -s)"
cpus="$(nproc)"
cat > "$work/slurm.conf" <<CONF
ClusterName=ngdftest
SlurmctldHost=$node
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmdSpoolDir=$work/slurmd
StateSaveLocation=$work/state
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
NodeName=$node CPUs=$cpus RealMemory=4000 State=UNKNOWN
PartitionName=ngdftest Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
mkdir -p "$work/slurmd" "$work/state"
export SLURM_CONF="$work/slurm.conf"
started_munge=0
if ! munge -n >/dev/null 2>&1; then
  mkdir -p /run/munge && chown munge:munge /run/munge
  [[ -f /etc/munge/munge.key ]] || { mungekey -c 2>/dev/null || create-munge-key -f; chown munge:munge /etc/munge/munge.key; }
  runuser -u munge -- /usr/sbin/munged
  started_munge=1
  for _ in $(seq 1 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
fi
munge -n >/dev/null 2>&1 || fail "munged did not start"
cleanup() {
  [[ -f "$work/slurmd.pid" ]] && kill "$(cat "$work/slurmd.pid")" 2>/dev/null || true
  [[ -f "$work/slurmctld.pid" ]] && kill "$(cat "$work/slurmctld.pid")" 2>/dev/null || true
  [[ $started_munge -eq 1 ]] && pkill -x munged 2>/dev/null || true
  sleep 1
  [[ -n "${NGDF_KEEP:-}" ]] || rm -rf "$work"
}
trap cleanup EXIT
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 1 50); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 0.2
done
sinfo -h -o %T | grep -q idle || fail "the single-node Slurm did not come up"

cat > "$work/jobs.toml" <<TOML
seed = 0
candidates = 300
positives = ["filtered"]
[[objects]]
family = "bottle"
seeds = [8]
[[objects]]
family = "mug"
seeds = [8]
[dataset]
queries = 5000
views = 2
near_fraction = 0.5
eval_queries = 10
TOML
echo "== slurm_test: local executor"
"$ngdf" jobs plan "$work/jobs.toml" --out "$work/local" >/dev/null
"$ngdf" jobs run "$work/local" >/dev/null
"$ngdf" jobs merge "$work/local"
echo "== slurm_test: sbatch --array on a single-node Slurm ($cpus CPUs)"
"$ngdf" jobs plan "$work/jobs.toml" --out "$work/slurm" >/dev/null
"$ngdf" jobs slurm "$work/slurm" --out "$work/shards.sbatch" --ngdf "$ngdf" --cpus-per-task 1 --time 00:20:00 --mem 1G
sbatch --wait --quiet "$work/shards.sbatch" || fail "an array task failed: $(cat "$work"/slurm/logs/*.stderr)"
"$ngdf" jobs merge "$work/slurm"
for f in grasps.parquet merged.json; do
  cmp "$work/local/merged/$f" "$work/slurm/merged/$f" || fail "merged/$f differs between Slurm and the local executor"
done
echo "slurm_test: passed (Slurm's merge is byte-identical to the local executor's)"
