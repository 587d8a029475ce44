"""Ocean models: readers of ROMS / depth-level / CF products (:func:`open_reader`), analytic
fields (:mod:`pipeline.ocean.zoo`), the ROMS file generator (:func:`write_roms`), fetch + cache
of per-mission subsets (:func:`fetch`, :func:`open_fetched`) and sawtooth depth averages."""

from pipeline.ocean.average import depth_averaged
from pipeline.ocean.base import AnalyticField, Coverage, OceanReader, Sample
from pipeline.ocean.fetch import FetchResult, fetch, open_fetched
from pipeline.ocean.generator import write_roms
from pipeline.ocean.source import open_reader

__all__ = ["AnalyticField", "Coverage", "FetchResult", "OceanReader", "Sample", "depth_averaged", "fetch",
           "open_fetched", "open_reader", "write_roms"]
