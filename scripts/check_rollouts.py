"""Reads a file `praxis export rollouts` wrote, as a trainer would, and checks it holds together.

For praxis's JSONL (`--format jsonl`): every turn's logprobs are one per completion id and never above 0; every
image file named is there; and where an episode is one sequence, each turn's prompt then completion ids are a
prefix of it, its loss mask is 1 exactly on the turns' completions and its logprobs are the turns' own. For TRL's and
verifiers' rows: the completion ids, masks and logprobs line up and the image parts match the images. The standard
library only, so it runs where the trainer's Python is.

usage: check_rollouts.py FILE [--format jsonl|trl|verifiers|messages]
exit 0 when every record holds, 1 naming the first that does not.
"""

import argparse
import json
import pathlib
import sys


class Bad(Exception):
    pass


def need(ok, what):
    if not ok:
        raise Bad(what)


def check_images(folder, images):
    for image in images:
        path = image if isinstance(image, str) else image.get("path")
        if path is not None:
            need((folder / path).is_file(), f"image file {path} is missing")


def check_praxis(folder, record):
    need(record["format"] == "praxis-rollouts/1", f"format {record['format']!r}")
    turns = record["turns"]
    for t in turns:
        lp = t["completion_logprobs"]
        need(len(lp) in (0, len(t["completion_ids"])), f"step {t['step']}: {len(lp)} logprobs")
        need(all(x <= 0 for x in lp), f"step {t['step']}: a logprob above 0")
        check_images(folder, t["images"])
    seq = record.get("sequence")
    if seq is None:
        return False
    ids, mask, lps = seq["ids"], seq["loss_mask"], seq["logprobs"]
    need(len(mask) == len(ids) and len(lps) in (0, len(ids)), "sequence lengths differ")
    need(seq["prompt_len"] == len(turns[0]["prompt_ids"]), "prompt_len is not the first prompt's length")
    want = [0] * len(ids)
    for t in turns:
        rebuilt = t["prompt_ids"] + t["completion_ids"]
        need(ids[: len(rebuilt)] == rebuilt, f"step {t['step']}: prompt + completion is not a prefix of the sequence")
        start = len(t["prompt_ids"])
        for i, lp in enumerate(t["completion_logprobs"] or [None] * len(t["completion_ids"])):
            want[start + i] = 1
            if lps and lp is not None:
                need(lps[start + i] == lp, f"step {t['step']}: logprob {i} differs from the turn's")
    need(mask == want, "the loss mask is not 1 exactly on the completions")
    need(sum(mask) == sum(len(t["completion_ids"]) for t in turns), "mask count")
    return True


def image_parts(messages):
    return sum(
        1
        for m in messages
        if isinstance(m["content"], list)
        for p in m["content"]
        if p["type"] in ("image", "image_url")
    )


def check_row(folder, row, mask_key, logprob_key):
    n = len(row["completion_ids"])
    need(len(row[mask_key]) == n, f"{mask_key} length")
    if row[logprob_key] is not None:
        need(len(row[logprob_key]) == n, f"{logprob_key} length")
        lps = [lp for lp, m in zip(row[logprob_key], row[mask_key]) if m]
        need(all(x <= 0 for x in lps), "a logprob above 0")
    need(row[mask_key][-1] == 1 if n else True, "the last token is not sampled")
    if "images" in row:
        need(image_parts(row["prompt"] + row["completion"]) == len(row["images"]), "image parts vs images")
        check_images(folder, row["images"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("file", type=pathlib.Path)
    parser.add_argument("--format", default="jsonl", choices=["jsonl", "trl", "verifiers", "messages"])
    args = parser.parse_args()
    folder = args.file.parent
    records = sequences = 0
    for line_no, line in enumerate(args.file.read_text().splitlines(), 1):
        if not line.strip():
            continue
        record = json.loads(line)
        try:
            if args.format == "jsonl":
                sequences += check_praxis(folder, record)
            elif args.format == "trl":
                check_row(folder, record, "env_mask", "logprobs")
            elif args.format == "verifiers":
                check_row(folder, record, "completion_mask", "completion_logprobs")
                need(len(record["prompt_mask"]) == len(record["prompt_ids"]), "prompt_mask length")
            else:
                need(record["messages"][-1]["role"] == "assistant", "a transcript that does not end in a reply")
                need(image_parts(record["messages"]) == len(record["images"]), "image parts vs images")
                check_images(folder, record["images"])
        except (Bad, KeyError, TypeError, IndexError) as e:
            print(f"{args.file}:{line_no}: {type(e).__name__}: {e}", file=sys.stderr)
            return 1
        records += 1
    print(f"{args.file}: {records} records hold ({sequences} sequences rebuilt from their turns)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
