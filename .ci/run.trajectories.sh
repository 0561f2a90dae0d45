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
./target/release/examples/trajectory --steps 200 --every 50 --gsd target/ci/t.gsd \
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
# an exact restart: 200 steps, a checkpoint, 200 more from it on another thread count, against
# 400 uninterrupted steps: the final checkpoints are the same bytes
./target/release/examples/shear --steps 300 --equilibrate 100 --blocks 5 --threads 1 \
  --checkpoint target/ci/whole.ckpt
./target/release/examples/shear --steps 100 --equilibrate 100 --blocks 5 --threads 1 \
  --checkpoint target/ci/half.ckpt
./target/release/examples/shear --steps 300 --equilibrate 100 --blocks 5 --threads 2 \
  --restart target/ci/half.ckpt --checkpoint target/ci/continued.ckpt
cmp target/ci/whole.ckpt target/ci/continued.ckpt
