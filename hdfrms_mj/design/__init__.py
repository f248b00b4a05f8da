"""The designer's models: exact beam theory, the assumed-mode model, feasibility."""
