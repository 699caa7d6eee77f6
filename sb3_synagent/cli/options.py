"""Options shared by several sub-commands."""

from __future__ import annotations


def parse_env_kwargs(items: list[str]) -> dict:
    """``key:value`` pairs, each value read as YAML (never evaluated as Python)."""
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--env-kwargs: '{item}' is not KEY:VALUE")
        out[key] = yaml.safe_load(value)
    return out


def add_torch_threads(parser) -> None:
    parser.add_argument("--torch-threads", type=int, default=None, metavar="N",
                        help="threads torch may use (default: torch's choice; on 2 cores, 1 "
                             "was faster: the environment then keeps a core)")


def apply_torch_threads(args) -> None:
    if getattr(args, "torch_threads", None):
        import torch

        if args.torch_threads < 1:
            raise ValueError(f"--torch-threads must be at least 1, got {args.torch_threads}")
        torch.set_num_threads(args.torch_threads)
