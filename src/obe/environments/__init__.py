"""Environments of the paper: tabular MDP arrays, gymnasium wrappers, batched Acrobot. Importing
this package registers ``obe/Chain-v0`` and ``obe/Taxi-v0`` with gymnasium."""
import gymnasium as gym

from .tabular import TAXI_GRID, TabularMDP, chain, frozen_lake, make_model, taxi

__all__ = ["TabularMDP", "chain", "taxi", "frozen_lake", "make_model", "TAXI_GRID", "register"]


def register() -> None:
    """Register ``obe/Chain-v0`` and ``obe/Taxi-v0`` with gymnasium (idempotent)."""
    for env_id, entry in (("obe/Chain-v0", "obe.environments.gym_env:ChainEnv"),
                          ("obe/Taxi-v0", "obe.environments.gym_env:TaxiEnv")):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry)


register()
