"""The evaluator: a design and its lookup table → ΔP(Q), blocking, step responses, requirements and score."""
