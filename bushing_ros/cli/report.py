"""`bushing report`: a campaign against a model, as figures and report.md (no fitting)."""

from pathlib import Path

from ..errors import BadInput
from .log_input import add_log_options, read_input_logs

HELP = "test report of logs against a parameter file: figures (PNG) and report.md"


def add_arguments(p):
    p.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="campaign MCAP or CSV files")
    add_log_options(p)
    p.add_argument("--params", type=Path, default=None,
                   help="bushing parameter file (default: the paper's Table 2)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="directory for the figures and report.md")


def run(args) -> dict:
    from ..calibration.validation import model_forces, per_test_errors, pooled_error
    from ..model.joint_params import load_joint_model
    from ..paths import default_params
    from ..report.campaign_report import write_campaign_report

    params = args.params or default_params()
    model = load_joint_model(params, args.joint_name)
    campaign = read_input_logs(args)
    if not campaign.tests:
        raise BadInput(f"{', '.join(map(str, args.logs))}: no tests found in the log")
    forces = model_forces(model, campaign)
    errors = per_test_errors(model, [campaign], forces=[forces])
    overall = pooled_error(model, [campaign], None, [forces])
    out = write_campaign_report(args.output, campaign, forces, errors, overall, params, args.logs)
    print(f"report of {len(campaign.tests)} tests against {params}: overall Eq. 20 error "
          f"{overall:.4g} %; wrote {out['report']} and {len(out['figures'])} figures")
    return {"output": str(args.output), "tests": len(campaign.tests),
            "overall_error_pct": overall, **out}
