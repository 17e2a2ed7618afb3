"""Layer 1, the model: what a planner may ask of an arm (:class:`ArmModel`, in ``interface``), the fixed-base
Pinocchio arm (``robot``), the same arm on a free-floating base (``floating``), its collision geometry and
the scene's obstacles (``collision``), arms loadable by name (``registry``), URDF checks (``urdf``) and joint
motors (``motors``)."""

from pmke.model.interface import ArmModel, project, project_rows, redundancy

__all__ = ["ArmModel", "project", "project_rows", "redundancy"]
