"""Model layer: the configuration (units, sources, allowed ranges), the presets, and the
static model built from them (MuJoCo's mjModel idea: built once, read-only while simulating)."""
from pecfin.model.config import Config
from pecfin.model.build import Model, build_model
from pecfin.model.presets import PRESETS, preset
from pecfin.model.docfields import document_config_sections

document_config_sections()          # the sections' Parameters, from the field table

__all__ = ["Config", "Model", "PRESETS", "build_model", "preset"]
