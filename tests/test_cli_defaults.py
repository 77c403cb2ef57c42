"""CLI options default to the library's defaults and forward only what the user gave."""

from __future__ import annotations

import argparse
import inspect

import pytest

import albo
from albo import operators
from albo.cli._common import add_operator_arguments, build_operator
from albo.cli.spectrum import add_eigen_arguments
from shapes import icosphere


def parse(arguments):
    parser = argparse.ArgumentParser()
    add_operator_arguments(parser)
    add_eigen_arguments(parser)
    return parser, parser.parse_args(arguments)


def test_help_shows_the_defaults_read_from_the_library_functions(monkeypatch):
    parser, _ = parse([])
    text = parser.format_help()
    alpha = inspect.signature(operators.anisotropic_laplacian).parameters["alpha"].default
    k = inspect.signature(albo.eigen).parameters["k"].default
    assert f"(default {alpha:g})" in text and f"(default {k})" in text
    assert "--eigenpairs" not in text  # one name: -k
    # the help follows the library: a changed default shows without touching the CLI
    original = operators.anisotropic_laplacian
    signature = inspect.signature(original)

    def changed(*args, **options):
        return original(*args, **options)

    changed.__signature__ = signature.replace(
        parameters=[
            p.replace(default=3.5) if p.name == "alpha" else p
            for p in signature.parameters.values()
        ]
    )
    monkeypatch.setattr(operators, "anisotropic_laplacian", changed)
    assert "(default 3.5)" in parse([])[0].format_help()


def test_only_given_options_reach_the_operator(monkeypatch):
    calls = []
    monkeypatch.setattr(operators, "build", lambda kind, mesh, **o: calls.append((kind, o)))
    build_operator(icosphere(1), parse([])[1])
    build_operator(icosphere(1), parse(["--alpha", "5", "--angle", "90"])[1])
    build_operator(icosphere(1), parse(["--operator", "lb", "--alpha", "5", "--mass", "fem"])[1])
    assert calls[0] == ("alb", {})
    assert calls[1] == ("alb", {"alpha": 5.0, "angle": pytest.approx(1.5707963267948966)})
    assert calls[2] == ("lb", {"mass": "fem"})
