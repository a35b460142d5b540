"""ddpg_sac_lite: DDPG, twin DDPG and SAC for continuous control, small enough to read in an afternoon."""
__version__ = "0.1.0"

from .budget import budget  # noqa: E402
from .config import ALGOS, PRESETS, Config, ConfigError, make_config  # noqa: E402
from .envs import EnvError, make_env  # noqa: E402
from .evaluate import evaluate  # noqa: E402
from .train import CheckpointError, TrainingDiverged, load_agent, load_run, train  # noqa: E402

__all__ = ["budget", "ALGOS", "PRESETS", "Config", "ConfigError", "EnvError", "CheckpointError", "TrainingDiverged",
           "make_config", "make_env", "evaluate", "train", "load_run", "load_agent", "__version__"]
