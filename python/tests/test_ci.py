"""The README's test command and .ci/run run the same suite (the Rust tests, then this
package's python/test.sh)."""

import re


def test_readme_test_command_is_the_one_ci_runs(repo):
    readme = (repo / "README.md").read_text()
    blocks = re.findall(r"```sh\n(.*?)```", readme, flags=re.S)
    # the set-up's second command: install the system packages, then the test command
    setup = next(b.strip() for b in blocks if "apt-get install" in b)
    readme_cmd = setup.split("python3-venv && ", 1)[1]
    ci = (repo / ".ci" / "run").read_text().splitlines()
    ci_cmds = [ln.strip() for ln in ci if ln.strip().startswith("cargo test")]
    assert ci_cmds == [readme_cmd], (ci_cmds, readme_cmd)
    assert readme_cmd.endswith("python/test.sh")
