"""Test oracles: reference implementations the tests (and ``benchmarks/``) compare the
live code against.  Not part of any installed package."""
