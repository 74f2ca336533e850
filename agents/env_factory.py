"""The env of a run: its ``env_kwargs`` checked against the env's constructor, and the env built.

An unknown key, or a bad value the env refuses, is a :class:`~prosthesis_env.config.ConfigError`
naming it (``env_kwargs.alive_weight``), before anything is trained or written.  No torch or
stable-baselines3 here.
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from collections.abc import Mapping
from typing import Any, Optional

from prosthesis_env.config import ConfigError, apply_mapping


def _entry_point(env_id: str):
    import gymnasium as gym

    import prosthesis_env  # noqa: F401  (registers the ids)

    try:
        spec = gym.spec(env_id)
    except Exception:  # gymnasium raises its own error types, with suggestions
        known = sorted(k for k in gym.registry if k.startswith("Prosthesis"))
        raise ConfigError(f"env_id: unknown environment {env_id!r} (registered: {', '.join(known)})") from None
    ep = spec.entry_point
    if isinstance(ep, str):
        from gymnasium.envs.registration import load_env_creator

        ep = load_env_creator(ep)
    return spec, ep


def _dataclass_of(hint) -> Optional[type]:
    if dataclasses.is_dataclass(hint):
        return hint
    if typing.get_origin(hint) is typing.Union:
        for arg in typing.get_args(hint):
            if dataclasses.is_dataclass(arg):
                return arg
    return None


def env_constructor_kwargs(env_id: str, env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` ready for ``gymnasium.make``: unknown names refused, a mapping given for a
    dataclass-typed argument (``damper: {tau_s: 0.02}``) turned into that dataclass."""
    _, ctor = _entry_point(env_id)
    target = ctor.__init__ if inspect.isclass(ctor) else ctor
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return dict(env_kwargs)
    params = {n: p for n, p in sig.parameters.items() if n != "self"}
    accepts_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    try:
        hints = typing.get_type_hints(target)
    except Exception:
        hints = {}
    out = {}
    for name, value in env_kwargs.items():
        if name not in params and not accepts_any:
            known = ", ".join(n for n in params if n != "render_mode")
            raise ConfigError(f"env_kwargs: unknown key {name!r} for {env_id} (known: {known})")
        if name == "render_mode":
            raise ConfigError("env_kwargs.render_mode: set by the commands (evaluate --video), not the config")
        cls = _dataclass_of(hints.get(name))
        if cls is not None and isinstance(value, Mapping):
            try:
                value = apply_mapping(cls(), value, prefix=f"env_kwargs.{name}.")
            except ConfigError:
                raise
            except ValueError as exc:
                msg = str(exc)
                raise ConfigError(msg if msg.startswith("env_kwargs.") else f"env_kwargs.{name}.{msg}") from None
        out[name] = value
    return out


def make_env(env_id: str, env_kwargs: Mapping[str, Any], render_mode: Optional[str] = None):
    """``gymnasium.make(env_id, **env_kwargs)`` with the kwargs converted (see
    :func:`env_constructor_kwargs`)."""
    import gymnasium as gym

    kwargs = env_constructor_kwargs(env_id, env_kwargs)
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    return gym.make(env_id, **kwargs)


def validate_env(env_id: str, env_kwargs: Mapping[str, Any]):
    """Build the env once so that a bad kwarg is a ConfigError naming it, before any training.
    Returns its ``(observation_space, action_space)``."""
    try:
        env = make_env(env_id, env_kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        raise ConfigError(f"env_kwargs.{msg}" if ":" in msg.split(" ")[0] else f"env_kwargs: {msg}") from None
    spaces = env.observation_space, env.action_space
    env.close()
    return spaces
