"""Relation-instance datasets: chunked, atomically written, memory-mapped on reading."""

from affexp.data.dataset import Dataset, write_dataset
from affexp.data.records import InstanceRecord, SettingRecord, effect_of, stored_observation

__all__ = ["Dataset", "InstanceRecord", "SettingRecord", "effect_of", "stored_observation", "write_dataset"]
