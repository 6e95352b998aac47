"""The log-input options of every subcommand that reads logs (interfaces.md): topic names for
MCAP, columns / units / encoding for CSV. One place, so that every reader takes the same ones."""

import sys


def add_log_options(p):
    g = p.add_argument_group("log input")
    g.add_argument("--displacement-topic", default=None, metavar="TOPIC",
                   help="MCAP: displacement topic [/displacement]")
    g.add_argument("--force-topic", default=None, metavar="TOPIC",
                   help="MCAP: force topic [/force]")
    g.add_argument("--joint", "--joint-name", dest="joint_name", default=None, metavar="NAME",
                   help="MCAP: the joint to read; a multi-joint log (/displacement and /effort "
                        "with every joint) needs it, and a multi-joint --params file gives "
                        "that joint's model [axial]")
    g.add_argument("--columns", default=None,
                   help="CSV columns as role=name, e.g. time=t,displacement=x,force=F,test_id=run "
                        "[time_s, displacement_m, force_N, test_id]")
    g.add_argument("--units", default=None,
                   help="CSV units, e.g. mm/N/ms or displacement=mm,force=kN [m/N/s]")
    g.add_argument("--encoding", default=None, help="CSV text encoding [utf-8]")


def read_input_logs(args, paths=None):
    """The Campaign of `paths` (default: args.logs) read with the options above; what the
    reader had to do to the data (a damaged file recovered, records laid end to end) is said
    on stderr, since it changes what the numbers mean."""
    from ..logs import read_logs

    campaign = read_logs(args.logs if paths is None else paths,
                         displacement_topic=args.displacement_topic,
                         force_topic=args.force_topic, joint_name=args.joint_name,
                         columns=args.columns, units=args.units, encoding=args.encoding)
    prog = f"bushing {getattr(args, 'command', '')}".rstrip()
    if campaign.recovered:
        print(f"{prog}: note: {campaign.recovered}", file=sys.stderr)
    laid = int(campaign.meta.get("laid_end_to_end", 0) or 0)
    if laid:
        print(f"{prog}: note: {laid} record(s) whose time restarts laid end to end one sample "
              "apart: the model carries each one's memory into the next (to rest the specimen "
              "between tests, give the whole record, rests included, in one file)",
              file=sys.stderr)
    return campaign
