"""Variant choice: a probe that could not tell is not remembered."""

import subprocess

import pytest


def test_a_timed_out_probe_is_not_cached(tmp_path, monkeypatch):
    pytest.importorskip("mitsuba")
    from slsim.render import variant

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    calls = []

    def slow(*args, **kwargs):
        calls.append(args)
        raise subprocess.TimeoutExpired(args[0], kwargs.get("timeout"))

    monkeypatch.setattr(variant.subprocess, "run", slow)
    assert variant._probe("llvm_ad_spectral") is False
    assert not list(tmp_path.rglob("probe-*"))  # nothing remembered
    assert variant._probe("llvm_ad_spectral") is False
    assert len(calls) == 2  # asked again

    monkeypatch.setattr(variant.subprocess, "run", lambda *a, **k: subprocess.CompletedProcess(a, 0))
    assert variant._probe("llvm_ad_spectral") is True
    assert [p.read_text() for p in tmp_path.rglob("probe-*")] == ["ok"]
    monkeypatch.setattr(variant.subprocess, "run", slow)
    assert variant._probe("llvm_ad_spectral") is True  # a definite verdict is cached
