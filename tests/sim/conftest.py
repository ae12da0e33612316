"""The sweep specs of these tests name the built-in tasks, which the layer that owns them
registers (``flexhinf.experiments.sweep_tasks``; the CLI imports it the same way)."""

import flexhinf.experiments.sweep_tasks  # noqa: F401
