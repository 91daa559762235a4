"""Exchange formats: CL-CBS instances and schedules (clcbs), CSV tables (table), JSON-lines
state streams (jsonl), all sampled by re-integrating the plan with the model (sampling)."""
