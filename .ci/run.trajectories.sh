# Trajectories, thermo logs and exact restarts of the examples (sourced by .ci/run after the
# examples are built). Needs python3 with venv; installs the `gsd` reader and numpy into
# target/ci/venv.
echo "== trajectories: GSD and extended XYZ read back, logs, restarts"
mkdir -p target/ci
if ! python3 -c 'import ensurepip, venv' 2> /dev/null; then
  sudo -n true 2> /dev/null && SUDO="sudo -n" || SUDO=""
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq python3-venv
fi
if [ ! -x target/ci/venv/bin/python ]; then
  python3 -m venv target/ci/venv
  target/ci/venv/bin/pip install --quiet gsd numpy
fi
PY=target/ci/venv/bin/python
test -f .ci/check_trajectories.py
# the trajectory example's own sidecar checks (GSD with colloids, XYZ)
./target/release/examples/trajectory --steps 200 --trajectory-every 50 --gsd target/ci/t.gsd \
  --xyz target/ci/t.xyz --json target/ci/t.json --quiet
$PY .ci/check_trajectories.py --json target/ci/t.json --gsd target/ci/t.gsd --xyz target/ci/t.xyz
# fluid and shear: the same run written as GSD and as XYZ (runs are deterministic), 400 steps,
# a frame every 50 (8 frames), N = 4 * 10^2
for ext in gsd xyz; do
  ./target/release/examples/fluid --steps 300 --equilibrate 100 --threads 1 \
    --trajectory "target/ci/x.$ext" --trajectory-every 50 --log target/ci/fluid_log.csv --log-every 20
  ./target/release/examples/shear --steps 300 --equilibrate 100 --threads 1 \
    --trajectory "target/ci/s.$ext" --trajectory-every 50
done
$PY .ci/check_trajectories.py --pair target/ci/x.gsd target/ci/x.xyz --frames 8 --n 400 --dim 2
$PY .ci/check_trajectories.py --pair target/ci/s.gsd target/ci/s.xyz --frames 8 --n 400 --dim 2 --sheared
# the thermo log: a header and a row every 20 steps
test "$(wc -l < target/ci/fluid_log.csv)" -eq 21
# A checkpoint holds the paths of its run's files (the trajectory, the log, the checkpoint
# itself), and a continued run writes the files it is given: so that the checkpoints of two
# runs can be the same bytes, each run below works in its own folder under the same relative
# file names
EX="$PWD/target/release/examples"
fresh_dir() { rm -rf "$1" && mkdir -p "$1"; }
# an exact restart: 200 steps, a checkpoint, 200 more from it on another thread count, against
# 400 uninterrupted steps: the final checkpoints are the same bytes
for run in whole half continued; do fresh_dir "target/ci/shear_$run"; done
(cd target/ci/shear_whole && "$EX/shear" --steps 300 --equilibrate 100 --blocks 5 --threads 1 \
  --checkpoint run.ckpt)
(cd target/ci/shear_half && "$EX/shear" --steps 100 --equilibrate 100 --blocks 5 --threads 1 \
  --checkpoint run.ckpt)
(cd target/ci/shear_continued && "$EX/shear" --steps 300 --equilibrate 100 --blocks 5 \
  --threads 2 --restart ../shear_half/run.ckpt --checkpoint run.ckpt)
cmp target/ci/shear_whole/run.ckpt target/ci/shear_continued/run.ckpt
# a soak killed after step 2,500 (hidden test flag, status 3; last checkpoint at 2,000) and
# restarted: the same checkpoint bytes, log and JSON numbers (but the wall time) as the whole
# soak; its GSD read back by the gsd package with the same frame count
soak_ci() {
  (cd "target/ci/soak_$1" && "$EX/soak" --steps 3000 --equilibrate 500 --sample-every 10 \
    --blocks 5 --colloids 4 --checkpoint-every 1000 --trajectory-every 250 --log-every 100 \
    --quiet --checkpoint soak.ckpt --log soak.csv --trajectory soak.gsd --json soak.json \
    "${@:2}")
}
fresh_dir target/ci/soak_whole
fresh_dir target/ci/soak_killed
soak_ci whole
status=0
soak_ci killed --stop-after-steps 2500 || status=$?
test "$status" -eq 3
soak_ci killed --restart soak.ckpt --threads 2
for f in soak.ckpt soak.csv; do cmp "target/ci/soak_whole/$f" "target/ci/soak_killed/$f"; done
# the JSON numbers but the wall time; grep fails (and with it CI) on a missing file
grep -v wall_seconds target/ci/soak_whole/soak.json > target/ci/soak_whole.numbers
grep -v wall_seconds target/ci/soak_killed/soak.json > target/ci/soak_killed.numbers
test -s target/ci/soak_whole.numbers
cmp target/ci/soak_whole.numbers target/ci/soak_killed.numbers
$PY -c 'import gsd.hoomd, sys; a, b = (gsd.hoomd.open(p, "r") for p in sys.argv[1:]); assert len(a) == len(b) == 12, (len(a), len(b)); import numpy as np; assert all(np.array_equal(x.particles.position, y.particles.position) and np.array_equal(x.particles.image, y.particles.image) for x, y in zip(a, b))' \
  target/ci/soak_whole/soak.gsd target/ci/soak_killed/soak.gsd
