"""Writes a tiny Qwen2-architecture GGUF with random weights, for tests against a real llama-server.

No weights are downloaded: the network is made here with ggml's own writer (the `gguf` package). It is a real
Qwen2 graph (grouped-query attention with q/k/v biases, SwiGLU, RMS norm, RoPE) at toy size, with a byte-level
BPE vocabulary (the 256 GPT-2 byte tokens, merges learnt from the text praxis sends, and Qwen2.5's special and
tool-call tokens) and the real Qwen2.5 instruct chat template (qwen2.5-instruct.jinja beside this file, as shipped
with Qwen2.5-7B-Instruct), so llama-server renders prompts and parses `<tool_call>` replies as it does for Qwen.
Its replies are noise; only a grammar (a JSON schema) makes them calls. The same arguments write the same bytes.

With `--merges 0` the vocabulary is the byte tokens alone (and one merge of two control bytes, since llama.cpp wants
one) and `<|im_end|>` the one end of turn, so every text has one tokenisation: a reply's text
tokenised again gives back the ids it was sampled as (what the append-only test of token records needs to tell a
template's rewrite from a re-tokenisation).

With `--mmproj MMPROJ.gguf` it also writes a vision projector for it, as llama.cpp's mtmd loads one (tools/mtmd:
clip.cpp's loader, models/llava.cpp's graph): a two-layer CLIP-style ViT on 56x56 images in 14-pixel patches and
LLaVA's MLP projector ("mlp": mm.0, GELU, mm.2) into the text model's 64 dimensions, random weights too, so
llama-server accepts images for the tiny model (16 image tokens each) and the image path is tested for real.

usage: make-tiny-qwen2.py OUT.gguf [--seed N] [--merges N] [--mmproj MMPROJ.gguf]
"""

import argparse
import collections
import pathlib

import gguf
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
# Text the merges are learnt from: what praxis's prompts and the template are made of, so prompts tokenise to
# fewer tokens than bytes (the context a test needs stays small).
CORPUS = """
You are an embodied agent in a house. Each turn you see what the camera sees and call one function.
navigate forward backward left right turn_left turn_right look_up look_down steps
interact_pixel pick place open close activate deactivate x y report status success failure answer
{"name": "navigate", "arguments": {"direction": "forward", "steps": 2}}
{"name": "interact_pixel", "arguments": {"verb": "pick", "x": 500, "y": 440}}
{"name": "report", "arguments": {"status": "success"}}
the kitchen table chair sofa fridge microwave cabinet drawer lamp mug apple bowl book plate television door
You may call one or more functions to assist with the user query. function signatures within XML tags
For each function call, return a json object with function name and arguments within XML tags
Task: Go to the object. Observation: You are in the living room, facing north. Last action executed successfully.
"""
SPECIAL = [  # (text, token type): Qwen2.5's added tokens that the template and its tool-call format use
    ("<|endoftext|>", gguf.TokenType.CONTROL),
    ("<|im_start|>", gguf.TokenType.CONTROL),
    ("<|im_end|>", gguf.TokenType.CONTROL),
    ("<tool_call>", gguf.TokenType.USER_DEFINED),
    ("</tool_call>", gguf.TokenType.USER_DEFINED),
]


def bytes_to_unicode():
    """GPT-2's byte-to-character table (byte-level BPE writes every byte as one printable character)."""
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    cs = bs[:]
    n = 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return dict(zip(bs, map(chr, cs)))


def learn_merges(text, count):
    """Plain BPE over words (split on spaces, the space kept as the next word's prefix): `count` merges."""
    table = bytes_to_unicode()
    words = collections.Counter()
    for i, word in enumerate(text.split(" ")):
        piece = (" " if i else "") + word
        words[tuple(table[b] for b in piece.encode())] += 1
    merges = []
    for _ in range(count):
        pairs = collections.Counter()
        for word, n in words.items():
            for a, b in zip(word, word[1:]):
                pairs[(a, b)] += n
        if not pairs:
            break
        # Most frequent pair; ties broken by the pair itself, so the result does not depend on dict order.
        (a, b), _ = max(pairs.items(), key=lambda kv: (kv[1], kv[0]))
        merges.append((a, b))
        merged = collections.Counter()
        for word, n in words.items():
            out, i = [], 0
            while i < len(word):
                if i + 1 < len(word) and word[i] == a and word[i + 1] == b:
                    out.append(a + b)
                    i += 2
                else:
                    out.append(word[i])
                    i += 1
            merged[tuple(out)] += n
        words = merged
    return merges


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", type=pathlib.Path)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--merges", type=int, default=320, help="BPE merges learnt (0: byte tokens only)")
    parser.add_argument("--mmproj", type=pathlib.Path, help="also write a vision projector for it here")
    args = parser.parse_args()
    if args.mmproj:
        write_mmproj(args.mmproj, args.seed, text_embd=64)

    byte_tokens = [bytes_to_unicode()[b] for b in range(256)]
    merges = learn_merges(CORPUS.replace("\n", " "), args.merges)
    if not merges:
        # llama.cpp refuses a BPE vocabulary without merges: one of two control bytes no prompt or reply holds.
        table = bytes_to_unicode()
        merges = [(table[0], table[1])]
    tokens = byte_tokens + [a + b for a, b in merges]
    tokens = list(dict.fromkeys(tokens))  # a merge can make a token that exists already
    types = [gguf.TokenType.NORMAL] * len(tokens)
    # Byte tokens only: <|endoftext|> is left out, so <|im_end|> is the one end of turn (the template's), and a
    # reply never ends on a token the template does not write.
    specials = [(t, k) for t, k in SPECIAL if args.merges > 0 or t != "<|endoftext|>"]
    for text, kind in specials:
        tokens.append(text)
        types.append(kind)
    n_vocab = len(tokens)
    ids = {t: i for i, t in enumerate(tokens)}

    n_embd, n_head, n_head_kv, n_ff, n_layer = 64, 4, 2, 128, 2
    head_dim = n_embd // n_head
    rng = np.random.default_rng(args.seed)

    def w(*shape):  # numpy shape is ggml's reversed: (rows = outputs, cols = inputs)
        return (rng.standard_normal(shape) * 0.02).astype(np.float32)

    # Written beside the target and renamed, so a reader never sees half a file.
    tmp = args.out.with_name(args.out.name + ".tmp")
    writer = gguf.GGUFWriter(str(tmp), "qwen2")
    writer.add_name("praxis tiny qwen2 (random weights)")
    writer.add_context_length(32768)
    writer.add_embedding_length(n_embd)
    writer.add_block_count(n_layer)
    writer.add_feed_forward_length(n_ff)
    writer.add_head_count(n_head)
    writer.add_head_count_kv(n_head_kv)
    writer.add_rope_freq_base(1_000_000.0)
    writer.add_layer_norm_rms_eps(1e-6)
    writer.add_file_type(gguf.LlamaFileType.ALL_F32)
    writer.add_tokenizer_model("gpt2")
    writer.add_tokenizer_pre("qwen2")
    writer.add_token_list(tokens)
    writer.add_token_types(types)
    writer.add_token_merges([f"{a} {b}" for a, b in merges])
    writer.add_eos_token_id(ids["<|im_end|>"])
    writer.add_pad_token_id(ids.get("<|endoftext|>", ids["<|im_end|>"]))
    writer.add_bos_token_id(ids.get("<|endoftext|>", ids["<|im_end|>"]))
    writer.add_add_bos_token(False)
    writer.add_chat_template((HERE / "qwen2.5-instruct.jinja").read_text())

    writer.add_tensor("token_embd.weight", w(n_vocab, n_embd))
    for i in range(n_layer):
        p = f"blk.{i}."
        writer.add_tensor(p + "attn_norm.weight", np.ones(n_embd, np.float32))
        writer.add_tensor(p + "attn_q.weight", w(n_embd, n_embd))
        writer.add_tensor(p + "attn_q.bias", w(n_embd))
        writer.add_tensor(p + "attn_k.weight", w(n_head_kv * head_dim, n_embd))
        writer.add_tensor(p + "attn_k.bias", w(n_head_kv * head_dim))
        writer.add_tensor(p + "attn_v.weight", w(n_head_kv * head_dim, n_embd))
        writer.add_tensor(p + "attn_v.bias", w(n_head_kv * head_dim))
        writer.add_tensor(p + "attn_output.weight", w(n_embd, n_embd))
        writer.add_tensor(p + "ffn_norm.weight", np.ones(n_embd, np.float32))
        writer.add_tensor(p + "ffn_gate.weight", w(n_ff, n_embd))
        writer.add_tensor(p + "ffn_up.weight", w(n_ff, n_embd))
        writer.add_tensor(p + "ffn_down.weight", w(n_embd, n_ff))
    writer.add_tensor("output_norm.weight", np.ones(n_embd, np.float32))
    writer.add_tensor("output.weight", w(n_vocab, n_embd))

    writer.write_header_to_file()
    writer.write_kv_data_to_file()
    writer.write_tensors_to_file()
    writer.close()
    tmp.replace(args.out)
    print(f"{args.out}: qwen2, {n_vocab} tokens ({len(merges)} merges), {n_layer} layers of {n_embd}")


def write_mmproj(out, seed, text_embd):
    """A LLaVA-style projector ("mlp") with a CLIP ViT encoder, named and shaped as mtmd's clip loader reads them."""
    image_size, patch, n_embd, n_ff, n_head, n_layer, proj = 56, 14, 32, 64, 2, 2, 64
    n_pos = (image_size // patch) ** 2
    rng = np.random.default_rng(seed + 1)

    def w(*shape):
        return (rng.standard_normal(shape) * 0.02).astype(np.float32)

    tmp = out.with_name(out.name + ".tmp")
    writer = gguf.GGUFWriter(str(tmp), "clip")
    writer.add_name("praxis tiny projector (random weights)")
    writer.add_file_type(gguf.LlamaFileType.ALL_F32)
    writer.add_bool("clip.has_vision_encoder", True)
    writer.add_string("clip.projector_type", "mlp")
    writer.add_bool("clip.use_gelu", True)
    writer.add_uint32("clip.vision.image_size", image_size)
    writer.add_uint32("clip.vision.patch_size", patch)
    writer.add_uint32("clip.vision.embedding_length", n_embd)
    writer.add_uint32("clip.vision.feed_forward_length", n_ff)
    writer.add_uint32("clip.vision.block_count", n_layer)
    writer.add_uint32("clip.vision.projection_dim", proj)
    writer.add_uint32("clip.vision.attention.head_count", n_head)
    writer.add_float32("clip.vision.attention.layer_norm_epsilon", 1e-6)
    writer.add_array("clip.vision.image_mean", [0.5, 0.5, 0.5])
    writer.add_array("clip.vision.image_std", [0.5, 0.5, 0.5])
    # numpy shapes are ggml's reversed: a conv kernel (out, in, h, w), a linear layer (out, in).
    writer.add_tensor("v.patch_embd.weight", w(n_embd, 3, patch, patch).astype(np.float16))
    writer.add_tensor("v.patch_embd.bias", w(n_embd))
    writer.add_tensor("v.position_embd.weight", w(n_pos, n_embd))
    writer.add_tensor("v.pre_ln.weight", np.ones(n_embd, np.float32))
    writer.add_tensor("v.pre_ln.bias", np.zeros(n_embd, np.float32))
    for i in range(n_layer):
        p = f"v.blk.{i}."
        for norm in ("ln1", "ln2"):
            writer.add_tensor(p + norm + ".weight", np.ones(n_embd, np.float32))
            writer.add_tensor(p + norm + ".bias", np.zeros(n_embd, np.float32))
        for name in ("attn_q", "attn_k", "attn_v", "attn_out"):
            writer.add_tensor(p + name + ".weight", w(n_embd, n_embd))
            writer.add_tensor(p + name + ".bias", w(n_embd))
        writer.add_tensor(p + "ffn_up.weight", w(n_ff, n_embd))
        writer.add_tensor(p + "ffn_up.bias", w(n_ff))
        writer.add_tensor(p + "ffn_down.weight", w(n_embd, n_ff))
        writer.add_tensor(p + "ffn_down.bias", w(n_embd))
    writer.add_tensor("mm.0.weight", w(proj, n_embd))
    writer.add_tensor("mm.0.bias", w(proj))
    writer.add_tensor("mm.2.weight", w(text_embd, proj))
    writer.add_tensor("mm.2.bias", w(text_embd))
    writer.write_header_to_file()
    writer.write_kv_data_to_file()
    writer.write_tensors_to_file()
    writer.close()
    tmp.replace(out)
    print(f"{out}: clip projector (mlp), {image_size}px images in {n_pos} patches, into {text_embd} dims")


if __name__ == "__main__":
    main()
