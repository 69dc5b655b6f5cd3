"""Experiments: configs, the continual-learning runner, result files and plots."""

from xbar.experiments.config import ExperimentConfig, TaskSpec, load_config
from xbar.experiments.sequential import run_experiment

__all__ = ["ExperimentConfig", "TaskSpec", "load_config", "run_experiment"]
