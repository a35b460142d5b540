"""pytest --nbval-lax notebooks/ runs every notebook at smoke budget: the kernels inherit this variable."""
import os

os.environ["DDPG_SAC_LITE_BUDGET"] = "smoke"
os.environ.setdefault("MUJOCO_GL", "egl")
