"""The record layer: one :class:`~pipeline.records.base.Recorder` protocol (MCAP, Rerun), and the
results document, report and figures written from the stage results. Nothing here computes physics.
"""
