#!/usr/bin/env bash
# Demo files in robomimic's conventions (issue 16, item 4): a file from
# `dehp collect` is read the way robomimic's SequenceDataset reads one (h5py,
# by those keys: mask/<filter>, num_samples, obs/<key>, next_obs/<key>,
# actions, rewards, dones, env_args as JSON), states replay to a film, and
# files from elsewhere (robomimic's own key order, no checksums, no states)
# are read, while image observations and an inconsistent next_obs are
# refused with a message.
set -euo pipefail
dehp=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
py=/usr/bin/python3
fail() { echo "FAIL: $*"; exit 1; }

"$dehp" collect --task=point_insert --episodes=25 --out="$work/demos.h5" --threads=1 > /dev/null 2>&1
$py - "$work/demos.h5" <<'PY'
import json, sys
import h5py
import numpy as np

f = h5py.File(sys.argv[1], "r")
data = f["data"]
env_meta = json.loads(data.attrs["env_args"])  # robomimic: FileUtils.get_env_metadata_from_dataset
assert set(env_meta) >= {"env_name", "type", "env_kwargs"}, env_meta.keys()
assert env_meta["env_name"] == "point_insert"
obs_keys = env_meta["env_kwargs"]["obs_keys"]
assert obs_keys == data.attrs["obs_keys"].decode().split(","), obs_keys
# Numeric attributes are numbers, not strings.
for k in ("total", "seed", "horizon", "substeps"):
    assert isinstance(data.attrs[k], np.integer), (k, type(data.attrs[k]))
for k in ("action_noise", "control_dt"):
    assert isinstance(data.attrs[k], np.floating), (k, type(data.attrs[k]))

# SequenceDataset.load_demo_info: demos from a filter key, sorted by index.
def demos_of(filter_key):
    names = [e.decode("utf-8") for e in np.array(f["mask/" + filter_key][:])]
    return sorted(names, key=lambda n: int(n[5:]))
train, valid = demos_of("train"), demos_of("valid")
assert valid == ["demo_9", "demo_19"], valid
assert sorted(train + valid, key=lambda n: int(n[5:])) == ["demo_%d" % i for i in range(25)]
total = 0
for ep in train + valid:
    g = data[ep]
    n = int(g.attrs["num_samples"])
    total += n
    # SequenceDataset.get_dataset_for_ep: obs/<key>, next_obs/<key>, actions, ...
    obs = np.concatenate([g["obs/" + k][()] for k in obs_keys], axis=1)
    nxt = np.concatenate([g["next_obs/" + k][()] for k in obs_keys], axis=1)
    assert obs.shape == (n, 13) and obs.dtype == np.float32, obs.shape
    assert nxt.shape == obs.shape
    assert np.array_equal(nxt[:-1], obs[1:]), ep
    assert not np.array_equal(nxt[-1], obs[-1]), ep  # the observation after the last action
    assert g["actions"].shape == (n, 3) and np.abs(g["actions"][()]).max() <= 1.0
    assert g["rewards"].shape == (n,) and g["dones"].shape == (n,)
    assert g["dones"][-1] == 1 and g["rewards"][-1] == 1.0
    # states: time, qpos, qvel, act, mocap_pos, mocap_quat, float64
    s = g["states"][()]
    assert s.dtype == np.float64 and s.shape[0] == n, s.shape
    assert np.all(np.diff(s[:, 0]) > 0), "time must increase"
    # point_insert's point is qpos[0:3] and the observation's point_pos.
    assert np.allclose(s[:, 1:4], g["obs/point_pos"][()], atol=1e-6), ep
assert total == int(data.attrs["total"]), (total, data.attrs["total"])
print("robomimic-style read: %d train + %d valid demos, %d samples" % (len(train), len(valid), total))
PY

# The file replays to a film from its states.
"$dehp" replay "$work/demos.h5" > "$work/summary.txt"
grep -q "observation: 13 = point_pos(3) point_vel(3) target_error(3) hole_xy(2) post_xy(2)" \
    "$work/summary.txt" || { cat "$work/summary.txt"; fail "summary"; }
"$dehp" replay "$work/demos.h5" --demo=3 --video="$work/d3.mp4" --video_size=160x120 > "$work/r.txt"
[[ -s "$work/d3.mp4" && -s "$work/d3_sheet.png" ]] || fail "no film"
"$dehp" replay "$work/demos.h5" --demo=25 --video="$work/x.mp4" > "$work/bad.txt" 2>&1 &&
    fail "demo 25 of 25 accepted"
grep -q "demos 0..24" "$work/bad.txt" || { cat "$work/bad.txt"; fail "--demo range message"; }

# Files from elsewhere.
$py - "$work" <<'PY'
import sys
import h5py
import numpy as np
w = sys.argv[1]
src = h5py.File(w + "/demos.h5", "r")
keys = src["data"].attrs["obs_keys"].decode().split(",")
def plain(path, image=False, bad_next=False):
    # robomimic's own layout: keys in any order, no checksums, no obs_keys
    # attribute, no states.
    with h5py.File(path, "w") as f:
        d = f.create_group("data")
        d.attrs["total"] = 0
        for i in range(3):
            s, g = src["data/demo_%d" % i], d.create_group("demo_%d" % i)
            for part in ("obs", "next_obs"):
                for k in reversed(keys):
                    g[part + "/" + k] = s[part + "/" + k][()]
            if image:
                g["obs/agentview_image"] = np.zeros((s["actions"].shape[0], 8, 8, 3), np.uint8)
            if bad_next:
                x = g["next_obs/point_pos"][()]; x[2, 0] += 1.0
                del g["next_obs/point_pos"]; g["next_obs/point_pos"] = x
            for k in ("actions", "rewards", "dones"):
                g[k] = s[k][()]
            g.attrs["num_samples"] = s["actions"].shape[0]
plain(w + "/plain.h5")
plain(w + "/image.h5", image=True)
plain(w + "/next.h5", bad_next=True)
PY
"$dehp" replay "$work/plain.h5" > "$work/plain.txt" || { cat "$work/plain.txt"; fail "plain file"; }
# No obs_keys attribute: the keys in name order, as h5py lists them.
grep -q "observation: 13 = hole_xy(2) point_pos(3) point_vel(3) post_xy(2) target_error(3)" \
    "$work/plain.txt" || { cat "$work/plain.txt"; fail "plain keys"; }
grep -q "states: none" "$work/plain.txt" || fail "plain states"
"$dehp" replay "$work/plain.h5" --video="$work/p.mp4" > "$work/p.txt" 2>&1 && fail "replayed without states"
grep -q "has no states" "$work/p.txt" || { cat "$work/p.txt"; fail "no-states message"; }
"$dehp" replay "$work/image.h5" > "$work/i.txt" 2>&1 && fail "image observations accepted"
grep -q "image observations are not supported" "$work/i.txt" || { cat "$work/i.txt"; fail "image message"; }
"$dehp" replay "$work/next.h5" > "$work/n.txt" 2>&1 && fail "inconsistent next_obs accepted"
grep -q "next_obs\[2\] is not obs\[3\]" "$work/n.txt" || { cat "$work/n.txt"; fail "next_obs message"; }
# pretrain refuses keys in another order than the task's (it would scramble
# the observation).
"$dehp" pretrain --task=point_insert --config=tests/data/point_insert_tiny_policy.textproto \
    --demos="$work/plain.h5" --out="$work/p.ckpt" > "$work/k.txt" 2>&1 && fail "scrambled keys accepted"
grep -q "observation keys hole_xy(2), point_pos(3)" "$work/k.txt" || { cat "$work/k.txt"; fail "key order message"; }
echo "robomimic layout: ok"
