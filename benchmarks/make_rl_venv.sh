#!/usr/bin/env sh
# The benchmark's own environment for `mesc bench --envs --vmas-python ...` and
# examples/train_evader.py: VMAS, torch (CPU) and stable-baselines3, none of them a
# dependency of mesc. It sees the packages of the Python that runs this script (mesc's own
# environment, an editable mesc included) through a .pth file that adds that environment's
# site-packages as a site directory (so that its own .pth files, the editable install's
# among them, are read too), and adds its own on top.
#   sh benchmarks/make_rl_venv.sh [python]      -> benchmarks/.venv-rl/bin/python
set -e
PY=${1:-python3}
HERE=$(cd "$(dirname "$0")" && pwd)
"$PY" -m venv "$HERE/.venv-rl"
SITE=$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
NEW=$("$HERE/.venv-rl/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "import site; site.addsitedir('$SITE')" > "$NEW/base-env.pth"
"$HERE/.venv-rl/bin/pip" install -q "torch==2.13.0+cpu" vmas "stable-baselines3>=2.3"
echo "$HERE/.venv-rl/bin/python"
