"""What the from-scratch tuning scripts (sac_tuning_table.py, sac_tuning_curves.py) read alike."""
import csv
import os


def expert_returns(summary):
    """{env: expert_return} of an imitation summary (imitate writes the expert's return it measured
    into every row of an environment); {} when the file does not exist."""
    if not os.path.exists(summary):
        return {}
    with open(summary) as f:
        return {r["env"]: float(r["expert_return"]) for r in csv.DictReader(f) if r.get("expert_return")}
