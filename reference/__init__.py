"""Independent Python reference implementation of the StewartPneumatic plant.

Implements docs/model.md with the paper's Lagrangian route for the platform (see
docs/reference.md).  numpy/scipy only, SI units, parameters from modelDescription.xml.
"""
from .params import load_params, model_variables, output_names, state_names, state_nominals
from .kinematics import (FKError, ModelDomainError, T_w, fk, geometry, ik, jacobian, jacobian_q,
                         joint_angle_gradients, joint_angles, joint_cosine_gradients, joint_cosines,
                         joint_model, rotation)
from .dynamics import (coriolis_matrix, generalized_external_force, gravity_vector,
                       jacobian_q_dot, joint_space, joint_stop_force, joint_stop_potential,
                       kinetic_energy, leg_accelerations, mass_matrix, mass_matrix_partials,
                       potential_energy, task_space)
from .model import derivatives, energy, initial_state, outputs
from .hybrid import (EVENT_KINDS, I_JOINT, N_INDICATORS, SLIP_NEG, SLIP_POS, SMOOTH, STUCK, Modes,
                     applied_forces, event_indicators, handle_event, initial_modes, joint_state)
from .simulation import simulate
from .hybrid import I_DOM, domain_indicator
from .valve import orifice_flow
from .valve_sizing import valve_cv_for_kv
from . import two_chamber          # the two-chamber model (docs/model.md 8.5), 36 states

__all__ = [
    "load_params", "model_variables", "output_names", "state_names", "state_nominals",
    "FKError", "ModelDomainError", "T_w", "fk", "geometry", "ik", "jacobian", "jacobian_q",
    "joint_angles", "rotation", "joint_angle_gradients", "joint_cosine_gradients",
    "joint_cosines", "joint_model",
    "coriolis_matrix", "generalized_external_force", "gravity_vector", "jacobian_q_dot",
    "joint_space", "kinetic_energy", "leg_accelerations", "mass_matrix", "mass_matrix_partials",
    "potential_energy", "task_space", "joint_stop_force", "joint_stop_potential",
    "derivatives", "energy", "initial_state", "outputs", "simulate",
    "EVENT_KINDS", "N_INDICATORS", "SLIP_NEG", "SLIP_POS", "SMOOTH", "STUCK", "Modes",
    "applied_forces", "event_indicators", "handle_event", "initial_modes", "I_JOINT", "joint_state",
    "I_DOM", "domain_indicator", "orifice_flow", "valve_cv_for_kv", "two_chamber",
]
