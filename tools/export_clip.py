#!/usr/bin/env python3
"""Exports a CLIP model from Hugging Face as a `clip` grounding backend for real cameras.

    python3 -m venv .venv-clip && .venv-clip/bin/pip install torch transformers onnx onnxruntime==1.31.1
    .venv-clip/bin/python tools/export_clip.py --model openai/clip-vit-base-patch32 --out models/clip
    # then, in a config file: [perception] models_dir = "models/clip"

Writes, per the ONNX contract (docs/perception.md):
  image_encoder.onnx  crops (N, 3, 224, 224) f32, CLIP-normalised -> embedding (N, D)
  text_encoder.onnx   tokens (1, 77) i64, padded with 0 after <|endoftext|> -> embedding (1, D)
  vocab.json, merges.txt  the model's BPE tokenizer files
  color.onnx          the synthetic backend's colour classifier (the colour part is backend-free)
  manifest.toml       the contract's parameters and every file's SHA-256

CLIP's text tower pools at the <|endoftext|> token (the largest id), and its attention is
causal, so the zero padding after it changes nothing. The export is checked against the PyTorch
model on a sample before the manifest is written.
"""

import argparse
import pathlib
import shutil
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from grounding_manifest import write_manifest  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="openai/clip-vit-base-patch32")
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "models/clip")
    ap.add_argument("--prompt", default="a photo of a {}")
    ap.add_argument("--temperature", type=float, default=0.01, help="softmax temperature over objects (CLIP: 1/100)")
    args = ap.parse_args()

    import numpy as np
    import onnxruntime as ort
    import torch
    from transformers import CLIPModel, CLIPTokenizer

    model = CLIPModel.from_pretrained(args.model).eval()
    tokenizer = CLIPTokenizer.from_pretrained(args.model)
    side = model.config.vision_config.image_size
    tokens = model.config.text_config.max_position_embeddings
    args.out.mkdir(parents=True, exist_ok=True)

    class Image(torch.nn.Module):
        def forward(self, crops):
            return model.get_image_features(pixel_values=crops)

    class Text(torch.nn.Module):
        def forward(self, ids):
            return model.get_text_features(input_ids=ids)

    crops = torch.rand(2, 3, side, side)
    torch.onnx.export(
        Image(), (crops,), args.out / "image_encoder.onnx", input_names=["crops"], output_names=["embedding"],
        dynamic_axes={"crops": {0: "N"}, "embedding": {0: "N"}}, opset_version=17,
    )
    row = tokenizer(args.prompt.format("red apple"))["input_ids"][:tokens]
    ids = torch.tensor([row + [0] * (tokens - len(row))], dtype=torch.int64)
    torch.onnx.export(Text(), (ids,), args.out / "text_encoder.onnx", input_names=["tokens"], output_names=["embedding"], opset_version=17)
    tokenizer.save_vocabulary(str(args.out))
    shutil.copy(ROOT / "models/synthetic/color.onnx", args.out / "color.onnx")

    # The ONNX models answer as the PyTorch one does.
    with torch.no_grad():
        want_image, want_text = Image()(crops).numpy(), Text()(ids).numpy()
    providers = ["CPUExecutionProvider"]
    got_image = ort.InferenceSession(str(args.out / "image_encoder.onnx"), providers=providers).run(None, {"crops": crops.numpy()})[0]
    got_text = ort.InferenceSession(str(args.out / "text_encoder.onnx"), providers=providers).run(None, {"tokens": ids.numpy()})[0]
    assert np.allclose(got_image, want_image, atol=1e-4), "image encoder export differs"
    assert np.allclose(got_text, want_text, atol=1e-4), "text encoder export differs"

    write_manifest(
        args.out,
        "clip",
        [],
        {
            "color": {"file": "color.onnx", "input": "histogram", "output": "color_prob"},
            "image_encoder": {
                "file": "image_encoder.onnx", "input": "crops", "output": "embedding", "crop": "box",
                "crop_px": side, "margin": 0.1,
                "mean": [float(m) for m in tokenizer_image_mean()], "std": [float(s) for s in tokenizer_image_std()],
            },
            "text_encoder": {
                "file": "text_encoder.onnx", "input": "tokens", "output": "embedding", "max_tokens": tokens,
                "tokenizer": "clip_bpe", "vocab": "vocab.json", "merges": "merges.txt", "prompt": args.prompt,
            },
            "similarity": {"kind": "cosine", "temperature": args.temperature},
        },
        comment=f"Exported from {args.model} by tools/export_clip.py.",
    )
    print(f"wrote {args.out}")


def tokenizer_image_mean():
    """CLIP's pixel normalisation (the image processor's defaults)."""
    return [0.48145466, 0.4578275, 0.40821073]


def tokenizer_image_std():
    return [0.26862954, 0.26130258, 0.27577711]


if __name__ == "__main__":
    main()
