"""Rewrite the observation space saved in shipped SB3 model zips as the env builds it today.

The env bounds the delay channel by what the env can draw (0.561 instead of 100). SB3's own
``Model.load(path, env=...)`` compares the saved space with the env's and refuses a model saved
before that. This rewrites only the ``observation_space`` entry of each zip's ``data``: the space of
the env the model was trained in (``meta.json``'s ``env_kwargs`` and ``n_pending``). Every other
member of the zip, the weights among them, is copied byte for byte.

    python baselines/refresh_observation_spaces.py [baselines/models]
"""

from __future__ import annotations

import glob
import json
import os
import sys
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def refresh(zip_path: str, space: object) -> bool:
    """Rewrite ``zip_path``'s saved observation space to ``space``; False if it already is."""
    from stable_baselines3.common.save_util import data_to_json

    with zipfile.ZipFile(zip_path) as z:
        members = [(info, z.read(info.filename)) for info in z.infolist()]
    data = json.loads(next(b for i, b in members if i.filename == "data"))
    entry = json.loads(data_to_json({"observation_space": space}))["observation_space"]
    if data["observation_space"].get("high") == entry.get("high") and data["observation_space"].get("low") == entry.get("low"):
        return False
    data["observation_space"] = entry
    tmp = zip_path + ".tmp"
    with zipfile.ZipFile(tmp, "w") as out:
        for info, blob in members:
            out.writestr(info, json.dumps(data, indent=4).encode() if info.filename == "data" else blob)
    os.replace(tmp, zip_path)
    return True


def main(argv: list[str] | None = None) -> int:
    from isobridge.env import SlidingBridgeEnv, env_kwargs_of

    root = (argv or sys.argv[1:] or [os.path.join(ROOT, "baselines", "models")])[0]
    for meta_path in sorted(glob.glob(os.path.join(root, "*", "seed*", "meta.json"))):
        folder = os.path.dirname(meta_path)
        zips = [z for z in ("model.zip", "final_model.zip") if os.path.isfile(os.path.join(folder, z))]
        if not zips:
            continue
        with open(meta_path) as f:
            meta = json.load(f)
        kwargs = dict(env_kwargs_of(meta), n_pending=meta["n_pending"])
        kwargs.pop("window_s", None)
        kwargs.pop("max_episode_steps", None)
        space = SlidingBridgeEnv(**kwargs).observation_space
        for z in zips:
            changed = refresh(os.path.join(folder, z), space)
            print(f"{os.path.join(folder, z)}: {'rewritten' if changed else 'already current'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
