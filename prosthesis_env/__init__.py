"""prosthesis_env: Gymnasium environments for variable-impedance control of an above-knee prosthesis.

Importing this package is light (numpy, numba, gymnasium, yaml): torch, stable-baselines3 and
pybullet are only imported by the parts that need them (optional extras ``train``, ``pybullet``).
"""

__version__ = "0.1.0"


# --- environment registration (entry-point strings: nothing is imported until gymnasium.make) ---


#: ``ProsthesisWalk-v1``'s registered kwargs (``-v0``'s add ``gait="v0"``): the task the README
#: reports (the quick start's, configs/envs/quickstart.yaml; a test keeps the two equal): damping
#: and stiffness, the stump penalised above 0.5 g over the whole stride, the step asymmetry weighted
#: 40.  The class's own defaults (``ProsthesisWalkEnv()``) are the milder ones of its docstring's table.
WALK_TASK = {
    "action_mode": "both",
    "deceleration_weight": 20.0,
    "comfort_decel_g": 0.5,
    "deceleration_window_s": None,
    "asymmetry_weight": 40.0,
    "failure_penalty": 100.0,
}

#: id -> (entry point, max_episode_steps, vector entry point, kwargs).  Each env counts its steps to the
#: registered limit itself (and refreshes its gait metrics there): Gymnasium refuses a vector entry
#: point beside additional_wrappers (docs/vector.md).  Every vector entry point is a native batched
#: env, N envs stepped in one compiled call: the walk's and the knee's envs/walk_vector.py, the
#: drop's envs/drop_vector.py.
_ENVS = {
    "ProsthesisDrop-v0": ("prosthesis_env.envs.drop_env:ProsthesisDropEnv", 100,  # 1 s at 10 ms
                          "prosthesis_env.envs.drop_vector:ProsthesisDropVectorEnv", {}),
    # v1: the tuned gait (configs/gait/default.yaml); v0: the earlier gait, frozen (configs/gait/v0.yaml),
    # on which the v0 results were measured (the env docstrings' Version History)
    "ProsthesisWalk-v1": ("prosthesis_env.envs.walk_env:ProsthesisWalkEnv", 2000,  # 20 s at 10 ms
                          "prosthesis_env.envs.walk_vector:ProsthesisWalkVectorEnv", WALK_TASK),
    "ProsthesisWalk-v0": ("prosthesis_env.envs.walk_env:ProsthesisWalkEnv", 2000,
                          "prosthesis_env.envs.walk_vector:ProsthesisWalkVectorEnv", {**WALK_TASK, "gait": "v0"}),
    # the semi-active knee stays on the v0 gait (its class default; why: docs/walking.md,
    # "The semi-active prosthesis")
    "ProsthesisKnee-v0": ("prosthesis_env.envs.knee_env:ProsthesisKneeEnv", 2000,
                          "prosthesis_env.envs.walk_vector:ProsthesisKneeVectorEnv", {}),
}

#: The tuning envs: a step is one trial (a walk of 20 s), not a control period, so they stay out of
#: :data:`ENV_IDS` (the control envs the ecosystem tests, the soak and the zoo file run).  The clinic
#: visit (docs/personalize.md) truncates itself after its ``visit_trials`` (an env argument): no step
#: limit here, no batched vector env.
_TUNE_ENVS = {
    "ProsthesisTune-v0": ("prosthesis_env.envs.tune_env:ProsthesisTuneEnv", None, None, {}),
}


#: The ids this package registers (a test or a user may register more on the same entry points).
ENV_IDS = tuple(_ENVS)
#: The tuning envs' ids
TUNE_ENV_IDS = tuple(_TUNE_ENVS)


def _register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    for env_id, (entry_point, limit, vector_entry_point, kwargs) in {**_ENVS, **_TUNE_ENVS}.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=limit,
                     vector_entry_point=vector_entry_point, kwargs=dict(kwargs))


_register_envs()
