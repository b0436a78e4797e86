"""python -m praxis_sims.eb_export: the splits file of EmbodiedBench's own episode order, for ``praxis pack import-eb``.

EB-Habitat's episodes reach its env through habitat-lab's shuffling iterator, and EmbodiedBench ships them only
as pickles, so the only faithful list of "episode i of subset s" is the one its env walks. This walks it: for each
subset it makes the env as EmbodiedBench's evaluator does, resets it through every episode, and writes
``{subset: [{"instruction", "episode_id", "scene_id"}, ...]}`` in that order. For EB-ALFRED, whose env loads entry
i of its splits file, it writes the env's own entries (``task``, ``repeat_idx``, ``instruction``) without a reset.

Run it in the Python that has EmbodiedBench (for EB-Habitat each reset loads a scene: minutes per subset)::

    PYTHONPATH=python-bridge/python python -m praxis_sims.eb_export --suite habitat --out splits-habitat.json
    praxis pack import-eb splits-habitat.json --suite habitat --out eb-habitat.jsonl
"""

import argparse
import json
import sys

from .embodiedbench import ALFRED_CLASS, HABITAT_CLASS, OwnGlobals, load

SUBSETS = {
    "alfred": ["base", "common_sense", "complex_instruction", "spatial", "visual_appearance", "long_horizon"],
    "habitat": ["base", "common_sense", "complex_instruction", "spatial_relationship", "visual_appearance",
                "long_horizon"],
}


def habitat_entries(env):
    entries = []
    for _ in range(int(env.number_of_episodes)):
        env.reset()
        entry = {"instruction": str(env.episode_language_instruction)}
        episode = env.current_episode() if hasattr(env, "current_episode") else None
        for key in ("episode_id", "scene_id"):
            value = episode.get(key) if isinstance(episode, dict) else getattr(episode, key, None)
            if value is not None:
                entry[key] = str(value)
        entries.append(entry)
    return entries


def alfred_entries(env):
    keep = ("task", "repeat_idx", "instruction")
    return [{k: entry[k] for k in keep if k in entry} for entry in env.dataset]


def export(suite, subsets, env_class=None, resolution=500):
    """``{subset: entries}`` in EmbodiedBench's order, each subset's env made as its evaluator makes it."""
    cls = load(env_class or (HABITAT_CLASS if suite == "habitat" else ALFRED_CLASS))
    out = {}
    for subset in subsets:
        with OwnGlobals():
            if suite == "habitat":
                env = cls(eval_set=subset, exp_name="praxis-export", down_sample_ratio=1.0, start_epi_index=0,
                          resolution=resolution, recording=False)
                out[subset] = habitat_entries(env)
            else:
                env = cls(eval_set=subset, exp_name="praxis-export", down_sample_ratio=1.0, selected_indexes=[],
                          resolution=resolution)
                out[subset] = alfred_entries(env)
            if hasattr(env, "close"):
                env.close()
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m praxis_sims.eb_export", description=__doc__.split("\n")[0])
    parser.add_argument("--suite", choices=sorted(SUBSETS), required=True)
    parser.add_argument("--subsets", help="comma-separated (default: all six)")
    parser.add_argument("--env-class", help="module:Class instead of EmbodiedBench's own")
    parser.add_argument("--resolution", type=int, default=500)
    parser.add_argument("--out", required=True, help="the splits file to write")
    args = parser.parse_args(argv)
    subsets = args.subsets.split(",") if args.subsets else SUBSETS[args.suite]
    unknown = [s for s in subsets if s not in SUBSETS[args.suite]]
    if unknown:
        parser.error(f"no subset {', '.join(unknown)} in EB-{args.suite}: one of {', '.join(SUBSETS[args.suite])}")
    result = export(args.suite, subsets, args.env_class, args.resolution)
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1, sort_keys=True)
        f.write("\n")
    counts = ", ".join(f"{s} {len(result[s])}" for s in subsets)
    print(f"wrote {args.out}: {counts}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
