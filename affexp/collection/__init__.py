"""The interaction phase: random settings, one interaction per action, parallel chunks."""

from affexp.collection.backends import run_jobs
from affexp.collection.config import CollectConfig, collect_settings_hash_parts
from affexp.collection.sampler import SamplerConfig, sample_scene, setting_streams

__all__ = ["CollectConfig", "SamplerConfig", "collect_settings_hash_parts", "run_jobs", "sample_scene",
           "setting_streams"]
