"""``ltlcert check-certificate FILE``: re-verify a region certificate without its search.

Example: ``ltlcert check-certificate runs/example1-s0/certify.json``

Every set listed in ``certify.json`` (written by ``ltlcert certify --engine regions``) is
propagated again as zonotopes with the file's own sets as the only reusable ones, and
``--samples`` states drawn inside the sets are simulated (``ltlcert.verify.check``). Exit
status 0: every set verified and no sampled state failed; 1: the certificate is rejected;
2: the file is not a region certificate.
"""

from __future__ import annotations

import json

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser("check-certificate", help="re-verify a region certificate",
                              description="Re-propagate every certified set of a "
                                          "certify.json without the search, and simulate "
                                          "sampled states inside the sets.")
    p.add_argument("file", metavar="FILE", help="a certify.json of certify --engine regions")
    p.add_argument("--run", default=None,
                   help="the policy's run directory (default: the one the file names)")
    p.add_argument("--samples", type=int, default=100_000,
                   help="states simulated inside the sets (default 100000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampled states")
    p.add_argument("--budget", type=float, default=float("inf"),
                   help="seconds for the whole check (sets left unchecked reject it)")
    p.add_argument("--json", action="store_true",
                   help="print the result as one JSON object (ltlcert.certificate_check/1)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ltlcert.errors import ConfigError
    from ltlcert.verify.check import check_certificate_file
    from ltlcert.verify.threads import single_thread

    if args.samples < 0:
        raise ConfigError(f"--samples must be ≥ 0, got {args.samples}")
    single_thread()
    res = check_certificate_file(args.file, run=args.run, samples=args.samples,
                                 seed=args.seed, budget=args.budget)
    if args.json:
        from ltlcert.outputs import with_schema

        print(json.dumps(with_schema("certificate_check", res)))
    elif res["accepted"]:
        print(f"certificate verified: {res['verified']} of {res['sets']} sets re-proved, "
              f"{res['samples']} sampled states simulated, 0 violations "
              f"({res['seconds']:.0f} s)")
    else:
        why = (f"set {res['rejected'][0]['set']}: {res['rejected'][0]['reason']}"
               if res["rejected"] else f"{res['violations']} sampled states fail")
        print(f"certificate rejected: {res['n_rejected']} of {res['sets']} sets not re-proved, "
              f"{res['violations']} of {res['samples']} sampled states fail (first: {why})")
    return 0 if res["accepted"] else 1
