"""Drives `praxis serve` with OpenEnv's own client (openenv-core, pinned in scripts/requirements-openenv.txt), for
the integration tests of tests/serve.rs; scripts/openenv/trainer_loop.py is the example for trainers.

    play URL PLAYS OUT [--sessions N]   each play of PLAYS (a JSON list of {"episode_id", "actions"}): reset to its
                                        episode, send its actions (praxis's canonical text, as traces hold them),
                                        write one JSON line per play to OUT; N sessions at once in one asyncio loop
                                        (OpenEnv's async client), each playing its share in turn. Every observation
                                        is checked to be of its own play; prints step latency p50/p99 and steps/s.
    faults URL EPISODE                  garbage, a binary frame, an unknown type, a bad action and a step before any
                                        reset, each answered with an error in a session that then plays on; and a
                                        client that disconnects mid-episode
    capacity URL N                      N sessions open, then one more: refused with CAPACITY_REACHED
    limits URL IDLE_S BYTES             a session idle past IDLE_S is closed, told why; a message over BYTES closes
                                        its session; a fresh session plays after both

Exit 0 when every check held; problems are printed and counted in the output.
"""

import argparse
import asyncio
import json
import re
import sys
import time

from openenv.core import GenericEnvClient


def step_data(action):
    """A step's data from an action's canonical text (`navigate(forward, 2)`, `skill(3)`, `report(success, "x")`);
    an object is sent as it is (a model's `message`, say)."""
    if isinstance(action, dict):
        return action
    m = re.fullmatch(r"(\w+)\((.*)\)", action)
    if m is None:
        raise ValueError(f"not an action: {action!r}")
    name, args = m.group(1), m.group(2)
    if name == "skill":
        return {"plan": [int(args)]}
    if name == "navigate":
        direction, steps = (a.strip() for a in args.split(","))
        return {"call": {"name": name, "arguments": {"direction": direction, "steps": int(steps)}}}
    if name == "interact_pixel":
        verb, x, y = (a.strip() for a in args.split(","))
        return {"call": {"name": name, "arguments": {"verb": verb, "x": float(x), "y": float(y)}}}
    if name == "report":
        status, _, answer = args.partition(",")
        arguments = {"status": status.strip()}
        if answer.strip():
            arguments["answer"] = json.loads(answer.strip())
        return {"call": {"name": name, "arguments": arguments}}
    raise ValueError(f"no step data for {action!r}")


async def play(env, spec, latencies):
    """One play over the async client; returns its record (with the problems seen)."""
    problems = []
    result = await env.reset(episode_id=spec["episode_id"])
    obs = result.observation
    play_id = obs["play_id"]
    rewards, step = [], obs["step"]

    def check(o):
        if o["episode_id"] != spec["episode_id"] or o["play_id"] != play_id:
            problems.append(f"{play_id}: an observation of {o['episode_id']}/{o['play_id']}")

    check(obs)
    for i, action in enumerate(spec["actions"]):
        if result.done:
            problems.append(f"{play_id}: done with {len(spec['actions']) - i} actions left")
            break
        started = time.perf_counter()
        result = await env.step(step_data(action))
        latencies.append(time.perf_counter() - started)
        obs = result.observation
        check(obs)
        rewards.append(result.reward)
        if not result.done:
            if obs["step"] != step + 1:
                problems.append(f"{play_id}: step {obs['step']} after step {step}")
            step = obs["step"]
            if isinstance(action, str) and [e["action"] for e in obs["executed"]] != [action]:
                problems.append(f"{play_id}: executed {obs['executed']} for {action}")
    if not result.done:
        problems.append(f"{play_id}: not done after its {len(spec['actions'])} actions")
    return {
        "episode_id": spec["episode_id"],
        "play_id": play_id,
        "rewards": rewards,
        "done": result.done,
        "result": obs["info"]["result"],
        "problems": problems,
    }


def cmd_play(args):
    with open(args.plays) as f:
        plays = json.load(f)
    records, latencies = [None] * len(plays), []

    async def session(k):
        env = GenericEnvClient(base_url=args.url)
        await env.connect()
        for i in range(k, len(plays), args.sessions):
            records[i] = await play(env, plays[i], latencies)
        await env.close()

    async def go():
        await asyncio.gather(*(session(k) for k in range(min(args.sessions, len(plays)))))

    started = time.perf_counter()
    asyncio.run(go())
    wall = time.perf_counter() - started
    with open(args.out, "w") as f:
        for r in records:
            f.write(json.dumps(r, sort_keys=True) + "\n")
    problems = [p for r in records if r for p in r["problems"]] + [f"play {i} missing" for i, r in enumerate(records) if r is None]
    latencies.sort()
    pct = lambda q: latencies[min(len(latencies) - 1, int(q * len(latencies)))] * 1000 if latencies else 0.0
    b = sum(1 for r in records if r and r["result"] and r["result"]["b"])
    print(json.dumps({"sessions": args.sessions, "plays": len(plays), "b": b, "steps": len(latencies),
                      "wall_s": round(wall, 3), "steps_per_s": round(len(latencies) / wall, 1),
                      "p50_ms": round(pct(0.5), 2), "p99_ms": round(pct(0.99), 2), "problems": problems}))
    return 1 if problems else 0


def cmd_faults(args):
    problems = []

    sync = GenericEnvClient(base_url=args.url).sync()
    with sync as env:
        inner = env._async  # the async client under the sync wrapper (openenv-core 0.3.0)
        loop_run = lambda coro: env._run(coro)
        try:
            env.step({"call": {"name": "report", "arguments": {"status": "success"}}})
            problems.append("a step before any reset was taken")
        except RuntimeError as e:
            if "EXECUTION_ERROR" not in str(e):
                problems.append(f"a step before reset: {e}")
        first = env.reset(episode_id=args.episode)

        async def raw(payload):
            # The client's own step would not write garbage, so its socket is written to directly.
            await inner._ws.send(payload)
            return await inner._receive()

        for payload, code in [("{not json", "INVALID_JSON"), (json.dumps({"type": "teleport"}), "UNKNOWN_TYPE"),
                              (json.dumps({"type": "step", "data": {"call": {"name": "fly"}}}), "VALIDATION_ERROR"),
                              (json.dumps({"type": "step", "data": {"plan": [1, 2]}}), "VALIDATION_ERROR"),
                              (json.dumps({"type": "step", "data": [1]}), "VALIDATION_ERROR"),
                              (b"\x00\x01binary", "INVALID_JSON")]:
            reply = loop_run(raw(payload))
            if reply.get("type") != "error" or reply["data"].get("code") != code:
                problems.append(f"{payload!r}: expected {code}, got {str(reply)[:200]}")
        # The session plays on: the episode is where the refusals left it.
        state = env.state()
        if state.get("step_count") != 0 or state.get("episode_id") != args.episode:
            problems.append(f"the refusals moved the episode: {state}")
        r = env.step({"call": {"name": "navigate", "arguments": {"direction": "turn_left", "steps": 1}}})
        if r.done or r.observation["step"] != 2:
            problems.append(f"the session did not play on after the refusals: step {r.observation['step']}")

    # A client that goes mid-episode, without a close message: the server writes its play as abandoned.
    async def vanish():
        client = GenericEnvClient(base_url=args.url)
        await client.connect()
        r = await client.reset(episode_id=args.episode)
        await client.step({"call": {"name": "navigate", "arguments": {"direction": "forward", "steps": 1}}})
        await client._ws.close()  # no {"type": "close"}: the socket just goes
        return r.observation["play_id"]

    vanished = asyncio.run(vanish())
    print(json.dumps({"first_play": first.observation["play_id"], "vanished_play": vanished, "problems": problems}))
    return 1 if problems else 0


def cmd_capacity(args):
    problems = []

    async def go():
        clients = [GenericEnvClient(base_url=args.url) for _ in range(args.n + 1)]
        for c in clients[: args.n]:
            await c.connect()
            await c.reset()
        extra = clients[args.n]
        await extra.connect()
        try:
            await extra.reset()
            problems.append(f"session {args.n + 1} was not refused")
        except RuntimeError as e:
            if "CAPACITY_REACHED" not in str(e):
                problems.append(f"session {args.n + 1}: {e}")
        await extra.close()
        # The open sessions still play.
        for c in clients[: args.n]:
            r = await c.step({"call": {"name": "navigate", "arguments": {"direction": "turn_right", "steps": 1}}})
            if r.observation["step"] != 2:
                problems.append("an open session stopped playing")
            await c.close()
        # Their slots are free again.
        again = GenericEnvClient(base_url=args.url)
        await again.connect()
        await asyncio.sleep(0.2)
        await again.reset()
        await again.close()

    asyncio.run(go())
    print(json.dumps({"problems": problems}))
    return 1 if problems else 0


def cmd_hold(args):
    async def go():
        env = GenericEnvClient(base_url=args.url, message_timeout_s=60)
        await env.connect()
        r = await env.reset(episode_id=args.episode)
        await env.step({"call": {"name": "navigate", "arguments": {"direction": "forward", "steps": 1}}})
        print(json.dumps({"holding": r.observation["play_id"]}), flush=True)
        try:
            said = await env._receive()
        except Exception as e:  # noqa: BLE001 - a closed socket is what a stopping server may leave
            said = {"closed": repr(e)}
        return r.observation["play_id"], said

    play_id, said = asyncio.run(go())
    print(json.dumps({"play": play_id, "said": said, "problems": []}))
    return 0


def cmd_limits(args):
    problems = []

    async def go():
        idle = GenericEnvClient(base_url=args.url)
        await idle.connect()
        played = (await idle.reset()).observation["play_id"]
        await asyncio.sleep(args.idle_s + 1.5)
        try:
            told = await idle._receive()  # the server's word before it closed the session
            if told.get("type") != "error" or "idle" not in told["data"]["message"]:
                problems.append(f"an idle session was told {told}")
        except Exception as e:  # noqa: BLE001 - any failure to be told is the problem reported
            problems.append(f"an idle session was not told why it closed: {e!r}")
        big = GenericEnvClient(base_url=args.url)
        await big.connect()
        big_play = (await big.reset()).observation["play_id"]
        try:
            await big.step({"message": {"content": "x" * (args.bytes + 1)}})
            problems.append("a message over the limit was read")
        except Exception:  # noqa: BLE001 - the server closes the socket; how the client words it varies
            pass
        fresh = GenericEnvClient(base_url=args.url)
        await fresh.connect()
        r = await fresh.reset()
        if r.done:
            problems.append("a fresh session could not play")
        await fresh.close()
        return played, big_play

    idle_play, big_play = asyncio.run(go())
    print(json.dumps({"idle_play": idle_play, "big_play": big_play, "problems": problems}))
    return 1 if problems else 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("play")
    a.add_argument("url"), a.add_argument("plays"), a.add_argument("out")
    a.add_argument("--sessions", type=int, default=1)
    b = sub.add_parser("faults")
    b.add_argument("url"), b.add_argument("episode")
    c = sub.add_parser("capacity")
    c.add_argument("url"), c.add_argument("n", type=int)
    d = sub.add_parser("limits")
    d.add_argument("url"), d.add_argument("idle_s", type=float), d.add_argument("bytes", type=int)
    h = sub.add_parser("hold")
    h.add_argument("url"), h.add_argument("episode")
    args = p.parse_args()
    commands = {"play": cmd_play, "faults": cmd_faults, "capacity": cmd_capacity, "limits": cmd_limits,
                "hold": cmd_hold}
    return commands[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
