#!/usr/bin/env python3
"""Writes the committed checkpoint seeds (fuzz/seeds/checkpoint_fuzz, fuzz/seeds/pickle_fuzz) with
Python's torch.save, the writer of the official checkpoints: a module's state dict, a training
checkpoint (model, optimizer state, epoch, argparse.Namespace), protocol 4, shared storages and
views. Storages stay under 256 bytes each so that pickle_fuzz's archive (storages "0".."31" of 256
bytes) holds them. Run: fuzz/make_python_seeds.py OUT_DIR (Debian python3-torch)."""
import argparse
import io
import os
import sys
import zipfile

import torch


def save(obj, path, **kw):
    torch.save(obj, path, **kw)
    with zipfile.ZipFile(path) as z:
        pkl = [n for n in z.namelist() if n.endswith("/data.pkl")][0]
        return z.read(pkl)


def main():
    out = sys.argv[1]
    ck = os.path.join(out, "checkpoint_fuzz")
    pk = os.path.join(out, "pickle_fuzz")
    os.makedirs(ck, exist_ok=True)
    os.makedirs(pk, exist_ok=True)
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Conv2d(2, 2, 2), torch.nn.BatchNorm2d(2), torch.nn.Linear(2, 1))
    items = {}
    items["python-state-dict"] = (net.state_dict(), {})
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    net(torch.rand(1, 2, 3, 3)).sum().backward()
    opt.step()
    items["python-training-checkpoint"] = (
        {"model": net.state_dict(), "optimizer": opt.state_dict(), "epoch": 3,
         "args": argparse.Namespace(lr=1e-3, name="x")}, {})
    base = torch.arange(12, dtype=torch.float32)
    items["python-views-protocol4"] = (
        {"a": base.view(3, 4), "t": base.view(3, 4).t(), "tail": base[2::3],
         "p": torch.nn.Parameter(torch.ones(2, dtype=torch.float64)),
         "i": torch.tensor([1, -2], dtype=torch.int32), "b": torch.tensor([True, False]),
         "h": torch.ones(3, dtype=torch.half), "bf": torch.ones(2, dtype=torch.bfloat16),
         "e": torch.zeros(0, 4), "s": torch.tensor(5)}, {"pickle_protocol": 4})
    for name, (obj, kw) in items.items():
        path = os.path.join(ck, name + ".pth")
        pkl = save(obj, path, **kw)
        with open(os.path.join(pk, name + ".pkl"), "wb") as f:
            f.write(pkl)


if __name__ == "__main__":
    main()
