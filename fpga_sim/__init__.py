"""The simulated covariance coprocessor: reference and golden models, job
validation, the Verilator build of the engine and the bridge to it."""

from fpga_sim.coprocessor import Coprocessor, CoprocessorError, CoprocessorResult
from fpga_sim.counts import (
    conventional_multiplications,
    our_multiplications,
    paper_multiplications,
)
from fpga_sim.golden import block_augment
from fpga_sim.reference import conventional_augment
from fpga_sim.validation import Job, Limits, ValidationError, validate_job, validate_request

__all__ = [
    "Coprocessor",
    "CoprocessorError",
    "CoprocessorResult",
    "Job",
    "Limits",
    "ValidationError",
    "block_augment",
    "conventional_augment",
    "conventional_multiplications",
    "our_multiplications",
    "paper_multiplications",
    "validate_job",
    "validate_request",
]
