"""The feed-drive digital twin: MuJoCo plant, sensing, drive, closed loop, recording, CLI."""

from twin.gl import choose_backend

choose_backend()   # before anything imports mujoco
