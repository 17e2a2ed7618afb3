"""Layer 4, judging a motion: figures of merit (``metrics``) and the base's (``reactions``: its motion on a free
base, the mount's reactions on a fixed one), the verdict on a motion (``validate``: its status), and the model
and reach checks before planning (``reach``)."""
