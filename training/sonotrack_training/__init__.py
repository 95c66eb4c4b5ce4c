"""Training and export of sonotrack's learned global-to-local pose refinement.

The edge (Rust, tract-onnx) runs what this package exports; nothing here is needed at run time.
Data come from `sonotrack-edge refine-dataset`, which writes each tracked session's windows with
the same code the edge uses to build its inputs, so training sees exactly what the edge will.
"""
