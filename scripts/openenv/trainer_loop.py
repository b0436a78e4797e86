"""The loop a trainer writes against `praxis serve`: OpenEnv's client for the env, any OpenAI-compatible server
(vLLM, SGLang, llama-server, Ollama, a hosted API) for the model.

Each turn's observation carries `request`: the chat-completions body `praxis run` would send its model for that
turn (system prompt, instruction, frame as a data URL, history, tool schema or plan schema, decoding). It goes to
the model server as it is, with the model's name put in; the reply's message goes back as the step, and the
server reads it exactly as `praxis run` reads a model's reply. Rewards follow `praxis serve --reward`.

    praxis serve episodes/packs/calls-mini.jsonl --port 8000 &
    python scripts/openenv/trainer_loop.py --env http://127.0.0.1:8000 \
        --model-url http://127.0.0.1:8011/v1 --model Qwen/Qwen2.5-VL-7B-Instruct --episodes 8

Needs openenv-core and requests (scripts/setup.sh puts both in .venv-openenv). A trainer keeps, per turn, the
request it sent, the reply and the reward: the rollout it trains on.
"""

import argparse
import json
import os
import sys

import requests
from openenv.core import GenericEnvClient


def chat(model_url, model, body, headers, timeout_s):
    body = dict(body, model=model)
    r = requests.post(f"{model_url}/chat/completions", json=body, headers=headers, timeout=timeout_s)
    r.raise_for_status()
    return r.json()["choices"][0]["message"]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", required=True, help="the praxis serve address (http://HOST:PORT)")
    p.add_argument("--model-url", required=True, help="the model server's base URL, ending in /v1")
    p.add_argument("--model", required=True, help="the served model name")
    p.add_argument("--episodes", type=int, default=4, help="episodes to play (the server's next ones)")
    p.add_argument("--api-key-env", default="OPENAI_API_KEY", help="the variable holding the API key, if any")
    p.add_argument("--timeout-s", type=float, default=600.0)
    args = p.parse_args()
    headers = {}
    if os.environ.get(args.api_key_env):
        headers["Authorization"] = f"Bearer {os.environ[args.api_key_env]}"
    played = []
    with GenericEnvClient(base_url=args.env, message_timeout_s=args.timeout_s).sync() as env:
        for _ in range(args.episodes):
            result = env.reset()
            obs, total = result.observation, 0.0
            while not result.done:
                # praxis's own headers name the turn; model servers ignore them (praxis's fake server keys on them).
                turn = {"x-praxis-episode": obs["episode_id"], "x-praxis-step": str(obs["step"]), **headers}
                message = chat(args.model_url, args.model, obs["request"], turn, args.timeout_s)
                result = env.step({"message": message})
                obs, total = result.observation, total + (result.reward or 0.0)
            row = obs["info"]["result"]
            played.append(row)
            print(json.dumps({"play": obs["play_id"], "return": total, "b": row["b"], "w": row["w"],
                              "steps": row["steps"], "outcome": row["outcome"]}), flush=True)
    b = sum(1 for r in played if r["b"])
    print(f"{len(played)} episodes, B = {b}/{len(played)}", file=sys.stderr)


if __name__ == "__main__":
    main()
