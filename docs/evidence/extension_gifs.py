"""Write the GIFs of docs/extensions.md (smaller than `mesc run --animate` writes).

python docs/evidence/extension_gifs.py
"""

from pathlib import Path

import mesc
from mesc.plotting import animate_game

HERE = Path(__file__).resolve().parents[1] / "extensions"
ROOT = Path(__file__).resolve().parents[2]

for name in ("two_evaders", "flee", "moving_obstacles"):
    result = mesc.run_scenario(str(ROOT / "examples" / f"{name}.toml"))
    animate_game(result, HERE / f"{name}.gif", fps=12, seconds_per_frame=2.0, size=(360, 360))
    print(name, mesc.game_metrics(result)["encircled"], (HERE / f"{name}.gif").stat().st_size // 1024, "KiB")
