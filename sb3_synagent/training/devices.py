"""``--device``: where policies, teachers and updates run (``auto``, ``cpu``, ``cuda[:N]``).

Resolved once, before any work: ``auto`` is the first CUDA GPU where torch sees one, else
the CPU; ``cuda`` or ``cuda:N`` without a visible GPU is an error that says what to give
instead. The scenes' physics always run in C MuJoCo on the CPU.
"""

from __future__ import annotations

import re

CHOICES = "auto, cpu, cuda or cuda:N"


def resolve_device(spec: str) -> str:
    """The torch device ``spec`` names on this machine (``"cpu"``, ``"cuda:0"``, ...)."""
    import torch

    text = str(spec).strip().lower()
    if text == "auto":
        return "cuda:0" if torch.cuda.is_available() else "cpu"
    if text == "cpu":
        return "cpu"
    match = re.fullmatch(r"cuda(?::(\d+))?", text)
    if match is None:
        raise ValueError(f"device {spec!r}: not one of {CHOICES}")
    if not torch.cuda.is_available():
        raise ValueError(
            f"device {spec!r}: torch sees no CUDA GPU on this machine (torch "
            f"{torch.__version__}); give --device cpu, or auto (the GPU where there is one)"
        )
    index = int(match.group(1) or 0)
    if index >= torch.cuda.device_count():
        raise ValueError(
            f"device {spec!r}: this machine has {torch.cuda.device_count()} CUDA GPU(s) "
            f"(cuda:0 to cuda:{torch.cuda.device_count() - 1})"
        )
    return f"cuda:{index}"


def device_option(text: str) -> str:
    """The argparse type of ``--device``: resolved when parsed, an error naming the choices."""
    import argparse

    try:
        return resolve_device(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
