"""The typed parameter loader (:mod:`sinav_sim.params`, which sinav_sim's world files use too), under
the name sinav_core's modules import it by: one mechanism for YAML files, ROS ``~`` parameters and
policy files."""

from sinav_sim.params import FieldError, ParamsError, field_help, from_mapping, from_yaml, param, to_mapping

__all__ = ["FieldError", "ParamsError", "field_help", "from_mapping", "from_yaml", "param", "to_mapping"]
