"""bedload from Python: configure, run, resume and analyse simulations with
the Rust library, and read run and sweep directories as xarray Datasets.

>>> import bedload
>>> cfg = bedload.Config("demo", time__spinup=0.1, time__duration=0.2)
>>> summary = bedload.run(cfg, out="runs/demo-short")    # GIL released; Ctrl-C checkpoints
>>> ds = bedload.open_run("runs/demo-short")             # xarray.Dataset, memory-mapped
>>> ds.q_star.plot()

Override keys are the config's dotted keys (``flow.tau_star``); as keyword
arguments write the dot as a double underscore (``flow__tau_star=0.09``) or
pass a dict (``**{"flow.tau_star": 0.09}``). Errors in a config are
``ValueError`` with the message the command line prints.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Optional, Union

from . import _native
from ._reader import UNITS, Sweep, open_run, open_sweep

__all__ = [
    "Config",
    "run",
    "resume",
    "analyze",
    "open_run",
    "open_sweep",
    "presets",
    "Sweep",
    "UNITS",
]
__version__ = _native.__version__


def _toml_value(v) -> str:
    """A Python value as a TOML literal (for ``key=value`` overrides)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if isinstance(v, int) else repr(float(v))
    if isinstance(v, (str, os.PathLike)):
        return json.dumps(os.fspath(v))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if hasattr(v, "item"):  # numpy scalars
        return _toml_value(v.item())
    raise ValueError(f"cannot write {v!r} ({type(v).__name__}) as a TOML value")


def _overrides(kw: dict) -> list:
    return [f"{k.replace('__', '.')}={_toml_value(v)}" for k, v in kw.items()]


class Config:
    """A resolved, validated configuration: a preset name or a TOML path,
    plus overrides (checked as ``bedload config PRESET --set key=value``
    checks them; a bad key or value raises ``ValueError`` with the CLI's
    message).

    ``Config("demo", flow__tau_star=0.09)``; ``cfg.set(**more)`` gives a new
    Config; ``cfg.check()`` makes every check a run makes before it starts
    (returns the time-step note or None); ``cfg.to_toml()`` is the complete
    commented file; ``cfg.to_dict()`` every key; ``cfg["flow.tau_star"]``
    one key.
    """

    def __init__(self, preset_or_path: Union[str, os.PathLike] = "demo", **overrides):
        self._native = _native.Config(os.fspath(preset_or_path), _overrides(overrides))

    @classmethod
    def from_toml(cls, text: str, name: str = "<string>", **overrides) -> "Config":
        """A config from TOML text."""
        c = cls.__new__(cls)
        c._native = _native.Config.from_toml(text, name, _overrides(overrides))
        return c

    def set(self, **overrides) -> "Config":
        """A new Config with more overrides (later ones win)."""
        c = Config.__new__(Config)
        n = self._native
        c._native = _native.Config(n.source, list(n.overrides) + _overrides(overrides))
        return c

    def check(self) -> Optional[str]:
        return self._native.check()

    def to_toml(self) -> str:
        return self._native.to_toml()

    def to_dict(self) -> dict:
        return json.loads(self._native.to_json())

    def __getitem__(self, key: str):
        v = self.to_dict()
        for part in key.split("."):
            if not isinstance(v, dict) or part not in v:
                raise KeyError(key)
            v = v[part]
        return v

    @property
    def name(self) -> str:
        return self._native.name

    @property
    def tau_star(self) -> float:
        return self._native.tau_star

    @property
    def source(self) -> str:
        return self._native.source

    @property
    def overrides(self) -> list:
        return list(self._native.overrides)

    def __repr__(self) -> str:
        extra = "".join(f", {o!r}" for o in self._native.overrides)
        return f"bedload.Config({self._native.source!r}{extra})"


def run(
    config_or_preset: Union[Config, str, os.PathLike] = "demo",
    out: Union[str, os.PathLike, None] = None,
    threads: Optional[int] = None,
    force: bool = False,
    **overrides,
) -> dict:
    """Run a simulation (``bedload run``) and return its summary as a dict.

    ``config_or_preset``: a :class:`Config`, a preset name or a TOML path;
    ``overrides`` as for :class:`Config`. ``out`` defaults to
    ``runs/<name>``; an existing run directory is an error unless
    ``force``. The run holds no GIL. Ctrl-C (KeyboardInterrupt) stops it at
    the next output frame with a checkpoint written, then re-raises;
    continue with :func:`resume`.
    """
    cfg = config_or_preset if isinstance(config_or_preset, Config) else Config(config_or_preset)
    if overrides:
        cfg = cfg.set(**overrides)
    out = Path(out) if out is not None else Path("runs") / cfg.name
    return json.loads(_native.run(cfg._native, str(out), threads, force))


def resume(run_dir: Union[str, os.PathLike], threads: Optional[int] = None) -> dict:
    """Continue an interrupted run from its latest checkpoint
    (``bedload resume``); the summary as a dict (``already_finished`` set
    when there was nothing to do)."""
    return json.loads(_native.resume(os.fspath(run_dir), threads))


def analyze(run_dir: Union[str, os.PathLike], out=None, **params) -> dict:
    """Analyse a run (``bedload analyze``) into ``out`` (default
    ``RUN/analysis``); returns the summary (``summary.json``) as a dict.

    ``params`` are the keys of the summary's ``params`` (``t_start``,
    ``window``, ``a_u``, ``tau_c_star``, ``column_size_d50``, ``bins``,
    ``entrain_dt``, ``height_ref`` = "top" or "centre", ``figures``,
    ``frame_time``); an unknown key is a ValueError.
    """
    return json.loads(
        _native.analyze(
            os.fspath(run_dir),
            None if out is None else os.fspath(out),
            json.dumps(params),
        )
    )


def presets() -> dict:
    """The built-in presets: name -> description."""
    return dict(_native.presets())
