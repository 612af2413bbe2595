"""Relation-instance datasets: one zarr store written block-wise in parallel, read block-wise."""

from affexp.data.dataset import Dataset, write_dataset
from affexp.data.matrix import FeatureMatrix, read_block
from affexp.data.records import InstanceRecord, SettingRecord, effect_of, stored_observation

__all__ = ["Dataset", "FeatureMatrix", "InstanceRecord", "SettingRecord", "effect_of", "read_block",
           "stored_observation", "write_dataset"]
