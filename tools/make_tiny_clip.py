#!/usr/bin/env python3
"""Writes perception_proc/tests/fixtures/tiny_clip/: a `clip` grounding backend with CLIP's
shapes and random weights, to test the clip path where real weights cannot be fetched.

- vocab.json, merges.txt: a small byte-level BPE in CLIP's format (the 256 byte symbols, each
  also with `</w>`, merges learned from the catalog's words, <|startoftext|>, <|endoftext|>).
- image_encoder.onnx: crops (N, 3, 224, 224) -> embedding (N, 512), a strided convolution,
  global pooling and a projection; text_encoder.onnx: tokens (1, 77) -> embedding (1, 512), an
  embedding table averaged over the tokens and projected. Seeded random weights.
- color.onnx: the synthetic backend's colour classifier (the colour part is backend-free).
- golden.json: token ids from Hugging Face's CLIPTokenizer (an independent implementation of
  CLIP's tokenizer) for test sentences, and onnxruntime outputs of both encoders.

Run through tools/make_tiny_clip.sh, which makes a venv with transformers (tokenizer only, no
torch), ftfy, numpy, onnx and onnxruntime.
"""

import collections
import json
import pathlib
import shutil
import sys
import tomllib

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from grounding_manifest import write_manifest  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "perception_proc/tests/fixtures/tiny_clip"
DIM, TOKENS, SIDE, MERGES = 512, 77, 224, 300
SENTENCES = [
    "a photo of a red apple",
    "a photo of a coke can",
    "A photo of the MUG, isn't it?",
    "a photo of something to drink 42",
    "a photo of a crème brûlée",
]


def byte_chars():
    """GPT-2's byte-to-unicode table, as CLIP uses it."""
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    cs = bs[:]
    n = 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return dict(zip(bs, [chr(c) for c in cs]))


def learn_bpe(words):
    """Plain BPE training over a word list: most frequent adjacent pair first, ties by name."""
    table = byte_chars()
    corpus = collections.Counter()
    for w in words:
        symbols = [table[b] for b in w.encode()]
        symbols[-1] += "</w>"
        corpus[tuple(symbols)] += 1
    merges = []
    for _ in range(MERGES):
        pairs = collections.Counter()
        for word, n in corpus.items():
            for a, b in zip(word, word[1:]):
                pairs[(a, b)] += n
        if not pairs:
            break
        best = min(pairs, key=lambda p: (-pairs[p], p))
        merges.append(best)
        merged = collections.Counter()
        for word, n in corpus.items():
            out, i = [], 0
            while i < len(word):
                if i + 1 < len(word) and (word[i], word[i + 1]) == best:
                    out.append(word[i] + word[i + 1])
                    i += 2
                else:
                    out.append(word[i])
                    i += 1
            merged[tuple(out)] += n
        corpus = merged
    return merges


def save(graph, path):
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="igrasp")
    model.ir_version = 8
    onnx.checker.check_model(model)
    path.write_bytes(model.SerializeToString())


def main():
    from transformers import CLIPTokenizer

    rng = np.random.default_rng(11)
    OUT.mkdir(parents=True, exist_ok=True)
    catalog = tomllib.loads((ROOT / "sim/catalog.toml").read_text())
    words = []
    for e in catalog["object"]:
        for phrase in [e["category"], e["super_category"], *e["synonyms"], *e["functions"], *e["colors"]]:
            words += phrase.split()
    words += "a photo of the something to".split() * 5
    merges = learn_bpe(words)
    table = byte_chars()
    vocab = [table[b] for b in range(256)] + [table[b] + "</w>" for b in range(256)]
    vocab += ["".join(m) for m in merges] + ["<|startoftext|>", "<|endoftext|>"]
    vocab = list(dict.fromkeys(vocab))
    (OUT / "vocab.json").write_text(json.dumps({t: i for i, t in enumerate(vocab)}, ensure_ascii=False))
    (OUT / "merges.txt").write_text("#version: 0.2\n" + "".join(f"{a} {b}\n" for a, b in merges))

    tok = CLIPTokenizer(str(OUT / "vocab.json"), str(OUT / "merges.txt"))
    ids = []
    for s in SENTENCES:
        row = tok(s)["input_ids"][:TOKENS]
        ids.append(row + [0] * (TOKENS - len(row)))

    # Image encoder: conv 32x32 stride 32 (7 x 7 cells) -> ReLU -> mean -> projection.
    conv = (rng.standard_normal((8, 3, 32, 32)) * 0.02).astype(np.float32)
    proj = (rng.standard_normal((8, DIM)) * 0.5).astype(np.float32)
    bias = (rng.standard_normal(DIM) * 0.1).astype(np.float32)
    save(
        helper.make_graph(
            [
                helper.make_node("Conv", ["crops", "conv"], ["c"], strides=[32, 32]),
                helper.make_node("Relu", ["c"], ["r"]),
                helper.make_node("GlobalAveragePool", ["r"], ["p"]),
                helper.make_node("Flatten", ["p"], ["f"], axis=1),
                helper.make_node("Gemm", ["f", "proj", "bias"], ["embedding"]),
            ],
            "tiny_clip_image",
            [helper.make_tensor_value_info("crops", TensorProto.FLOAT, ["N", 3, SIDE, SIDE])],
            [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, ["N", DIM])],
            [numpy_helper.from_array(conv, "conv"), numpy_helper.from_array(proj, "proj"), numpy_helper.from_array(bias, "bias")],
        ),
        OUT / "image_encoder.onnx",
    )
    emb = (rng.standard_normal((len(vocab), 16)) * 0.5).astype(np.float32)
    tproj = (rng.standard_normal((16, DIM)) * 0.5).astype(np.float32)
    tbias = np.zeros(DIM, np.float32)
    save(
        helper.make_graph(
            [
                helper.make_node("Gather", ["table", "tokens"], ["rows"], axis=0),
                helper.make_node("ReduceMean", ["rows"], ["mean"], axes=[1], keepdims=0),
                helper.make_node("Gemm", ["mean", "proj", "bias"], ["embedding"]),
            ],
            "tiny_clip_text",
            [helper.make_tensor_value_info("tokens", TensorProto.INT64, [1, TOKENS])],
            [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, [1, DIM])],
            [numpy_helper.from_array(emb, "table"), numpy_helper.from_array(tproj, "proj"), numpy_helper.from_array(tbias, "bias")],
        ),
        OUT / "text_encoder.onnx",
    )
    shutil.copy(ROOT / "models/synthetic/color.onnx", OUT / "color.onnx")

    # An input the Rust test rebuilds exactly: x[n, c, i, j] = ((7n + 3c + 5i + 11j) mod 17) / 17 in f32.
    n, c, i, j = np.meshgrid(np.arange(2), np.arange(3), np.arange(SIDE), np.arange(SIDE), indexing="ij")
    image_in = ((7 * n + 3 * c + 5 * i + 11 * j) % 17).astype(np.float32) / np.float32(17)
    image_session = ort.InferenceSession(str(OUT / "image_encoder.onnx"), providers=["CPUExecutionProvider"])
    text_session = ort.InferenceSession(str(OUT / "text_encoder.onnx"), providers=["CPUExecutionProvider"])
    golden = {
        "sentences": SENTENCES,
        "token_ids": ids,
        "image_input": "x[n, c, i, j] = ((7n + 3c + 5i + 11j) mod 17) / 17, n < 2",
        "image_output": image_session.run(None, {"crops": image_in})[0].tolist(),
        "text_output": [text_session.run(None, {"tokens": np.array([row], np.int64)})[0][0].tolist() for row in ids],
    }
    (OUT / "golden.json").write_text(json.dumps(golden, ensure_ascii=False))
    write_manifest(
        OUT,
        "clip",
        [],
        {
            "color": {"file": "color.onnx", "input": "histogram", "output": "color_prob"},
            "image_encoder": {
                "file": "image_encoder.onnx",
                "input": "crops",
                "output": "embedding",
                "crop": "box",
                "crop_px": SIDE,
                "margin": 0.1,
                "mean": [0.48145466, 0.4578275, 0.40821073],
                "std": [0.26862954, 0.26130258, 0.27577711],
            },
            "text_encoder": {
                "file": "text_encoder.onnx",
                "input": "tokens",
                "output": "embedding",
                "max_tokens": TOKENS,
                "tokenizer": "clip_bpe",
                "vocab": "vocab.json",
                "merges": "merges.txt",
                "prompt": "a photo of a {}",
            },
            "similarity": {"kind": "cosine", "temperature": 0.01},
        },
        comment="Random weights of CLIP's shapes, written by tools/make_tiny_clip.py: a test fixture, not a model.",
    )
    print(f"wrote {OUT} ({len(vocab)} tokens, {len(merges)} merges)")


if __name__ == "__main__":
    main()
