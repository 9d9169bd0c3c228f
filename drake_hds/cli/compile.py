"""``drake-hds compile``: a sequence skill's W_i and W_g from a precedence file
(:mod:`drake_hds.skills.compile`), printed with the stage walk that certifies them and
written as a spec fragment."""

import argparse
import math
import sys

from drake_hds._io import check_writable, write_atomically
from drake_hds.errors import InputError
from drake_hds.paths import find_precedence
from drake_hds.skills.compile import compile_precedence, format_fragment, load_precedence
from drake_hds.skills.report import format_sequence


def add_parser(subparsers) -> None:
    """Declares ``drake-hds compile`` in ``subparsers``."""
    parser = subparsers.add_parser(
        "compile",
        help="Write a skill's W_i and W_g from precedence relations, and certify them by "
        "analysing the result.",
        description="Reads relations such as 'B starts when A reaches its goal', 'A stops "
        "when B starts', 'A waits while B runs' and 'A and B run together', writes W_i and W_g "
        "with the weights of the paper's Section IV (-4 inhibition, -1.5 for one goal, -0.8 "
        "each for several), walks the stages of the result (as 'analyse skill') and refuses, "
        "naming the relation, when one is not realised or a margin is below --margin (exit "
        "code 1, nothing written).",
    )
    add_compile_arguments(parser)
    parser.set_defaults(func=run_compile)


def add_compile_arguments(parser: argparse.ArgumentParser) -> None:
    """Declares the options of ``drake-hds compile``."""
    parser.add_argument("precedence", metavar="PRECEDENCE.yaml",
                        help="a precedence file: a path, or a file name in "
                        "diagrams/precedence/ (e.g. frontal.yaml, Table I)")
    parser.add_argument("--out", required=True, metavar="SPEC_FRAGMENT.yaml",
                        help="where to write the skill's spec fragment")
    parser.add_argument("--margin", type=float, default=None, metavar="S",
                        help="the smallest margin every neuron must keep at every stage, in "
                        "stimulus units (default the file's, 0.2 unless it says otherwise)")


def run_compile(args: argparse.Namespace) -> int:
    """Runs ``drake-hds compile``: exit 0 with the fragment written, 1 when refused."""
    if args.margin is not None and not (math.isfinite(args.margin) and args.margin >= 0):
        raise InputError(f"--margin: expected a number >= 0, got {args.margin}")
    out = check_writable(args.out, key="--out", suffixes=(".yaml", ".yml"))
    spec, relations = load_precedence(find_precedence(args.precedence,
                                                      key=f"PRECEDENCE {args.precedence}"))
    compiled = compile_precedence(spec, relations, margin=args.margin)
    p = compiled.params
    width = max(len(c) for c in p.children)
    print(f"{spec.skill}: {len(relations)} relations over {', '.join(p.children)}")
    for key, M in (("W_i", p.W_i), ("W_g", p.W_g)):
        print(f"  {key}:")
        for child, row in zip(p.children, M, strict=True):
            print(f"    {child:<{width}} " + " ".join(f"{w:5.1f}" for w in row))
    if compiled.analysis is not None:
        print()
        print(format_sequence(compiled.analysis))
    if not compiled.ok:
        for refusal in compiled.refusals:
            print(f"refused: {refusal.message}", file=sys.stderr)
        return 1
    text = format_fragment(compiled, source=str(args.precedence))
    write_atomically(out, lambda tmp: tmp.write_text(text))
    print(f"\ncertified: every relation is realised with a margin of at least "
          f"{compiled.margin:g}; wrote {out}")
    return 0
