#!/usr/bin/env python3
"""Runs every command line of README.md and docs/*.md as written, so that the docs cannot drift.

    tests/docs/run_doc_commands.py --source REPO --build BUILD --work DIR [--slow] [FILE.md ...]

What is run: the lines of every shell code block (```sh, ```bash, ```shell, ```console) and the
`$ `-prompted lines of unlabeled blocks; blank and comment-only lines are skipped, a trailing
backslash joins lines. Each file runs in a fresh copy of the repository (no .git, build or out;
.venv linked, and build/release linked to BUILD, the build under test; in a temporary folder,
removed at the end, the logs staying in --work), from its root, as a
newcomer would after the README's first command: the README's first shell block is that
precondition (it builds build/release) and is not run. Each docs/*.md file starts with the
environment the README's lines left (its `export PATH=...`), not with its files. Lines of one
file share a shell state (working folder, exported variables, aliases), each line in its own
process group with a timeout; a line fails if it exits non-zero, times out or leaves processes
running.

Everything runs inside a private network namespace (its own loopback with a multicast route), so
udpm stays on this machine. Services are started in the background, not waited for: lines that
run `aldmpd` (but not --check/--help), LCM's `TCPService`, `lcm-logger` or `aldmp_sim_robot`, and
any line whose comment says "until Ctrl-C". A service must come up
(aldmpd: its "running at" line; TCPService: its port accepts connections), must still be running
when its block ends, and then stops with SIGTERM (aldmpd must exit 0). A new aldmpd stops the
previous one first (one daemon per URL).

Markers, an HTML comment on the line just before a block's fence (invisible when rendered):
    <!-- docs-test: not run: REASON -->   never run (needs a robot, a display, ...); keep these few
    <!-- docs-test: slow -->              run only with --slow (measurements of minutes)
    <!-- docs-test: timeout 600 -->       seconds per line (default 90)
Lines that run scripts/test.sh are never run (that is what runs this test).

Exit status: 0 when every line ran, 1 otherwise (each failure printed with file:line, the
command and its output), 77 when no network namespace can be made (ctest: skipped).
"""
import argparse
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SHELL_LANGUAGES = {"sh", "bash", "shell", "console"}
DEFAULT_TIMEOUT = 90.0
MARKER = re.compile(r"<!--\s*docs-test:\s*(.*?)\s*-->")
SKIP_EXIT = 77
MAX_NOT_RUN_BLOCKS = 3  # "few": more fails the test
ACTIVE_GROUPS = set()   # process groups of the running line and services, for a clean abort


def abort(signum, _frame):
    """ctest's timeout or ^C: nothing this test started may outlive it."""
    for group in list(ACTIVE_GROUPS):
        kill_group(group)
    sys.exit(128 + signum)


class Line:
    def __init__(self, file, number, text, block, options):
        self.file, self.number, self.text, self.block, self.options = file, number, text, block, options

    def where(self):
        return f"{self.file}:{self.number}"


def block_options(previous_line):
    found = MARKER.search(previous_line or "")
    options = {"timeout": DEFAULT_TIMEOUT}
    if not found:
        return options
    for part in found.group(1).split(";"):
        part = part.strip()
        if part.startswith("not run"):
            options["not_run"] = part.partition(":")[2].strip() or "marked not run"
        elif part == "slow":
            options["slow"] = True
        elif part.startswith("timeout"):
            options["timeout"] = float(part.split()[1])
        elif part:
            raise SystemExit(f"unknown docs-test marker '{part}'")
    return options


def extract(path, name):
    """The command lines of one markdown file, with the block index and the block's options."""
    lines = open(path, encoding="utf-8").read().split("\n")
    commands = []
    block = -1
    i = 0
    while i < len(lines):
        fence = re.match(r"^(\s*)```\s*([A-Za-z0-9_+-]*)", lines[i])
        if not fence:
            i += 1
            continue
        indent, language = fence.group(1), fence.group(2).lower()
        options = block_options(lines[i - 1] if i > 0 else "")
        block += 1
        i += 1
        pending, start = "", 0
        while i < len(lines) and not lines[i].lstrip().startswith("```"):
            text = lines[i][len(indent):] if lines[i].startswith(indent) else lines[i]
            if language not in SHELL_LANGUAGES:
                if language == "" and text.startswith("$ "):
                    commands.append(Line(name, i + 1, text[2:], block, options))
                i += 1
                continue
            if not pending:
                start = i + 1
                if not text.strip() or text.lstrip().startswith("#"):
                    i += 1
                    continue
            if text.endswith("\\"):
                pending += text[:-1] + "\n"
            else:
                commands.append(Line(name, start, pending + text, block, options))
                pending = ""
            i += 1
        i += 1
    return commands


def words_of(text):
    try:
        return shlex.split(text, comments=True)
    except ValueError:
        return text.split()


def service_kind(text):
    """'aldmpd', 'tcpservice', 'logger' for a line that starts a service, else None."""
    words = words_of(text)
    while words and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[0]):
        words = words[1:]  # VAR=value prefixes
    if not words:
        return None
    program = os.path.basename(words[0])
    if program == "aldmpd" and not {"--check", "--help", "-h"} & set(words):
        return "aldmpd"
    if "lcm.lcm.TCPService" in words:
        return "tcpservice"
    if program == "lcm-logger":
        return "logger"
    if program == "aldmp_sim_robot" or "until ctrl-c" in text.lower():
        return "service"
    return None


def make_root(source, build, root):
    shutil.rmtree(root, ignore_errors=True)
    ignored = {".git", "build", "out", ".venv"}
    shutil.copytree(source, root, symlinks=True,
                    ignore=lambda folder, names: [n for n in names if folder == source and
                                                  (n in ignored or n.startswith("build"))])
    venv = os.path.join(source, ".venv")
    if os.path.exists(venv):
        os.symlink(os.path.realpath(venv), os.path.join(root, ".venv"))
    os.makedirs(os.path.join(root, "build"))
    os.symlink(os.path.realpath(build), os.path.join(root, "build", "release"))


class Shell:
    """Runs lines one at a time, carrying cd, exported variables and aliases between them."""

    def __init__(self, root, work, state=None):
        self.root, self.work = root, work
        self.state = os.path.join(work, "state.sh")
        with open(self.state, "w") as f:
            if state:
                f.write(state)
            f.write(f"cd {shlex.quote(root)}\n")
        self.services = []  # (kind, line, process, log)

    def script(self, text, service=False):
        # A service's shell survives the SIGTERM of its process group (trap), so that its exit
        # status is the program's.
        return (("trap : TERM INT\n" if service else "") +
                "source \"$DOCS_STATE\" >/dev/null 2>&1; shopt -s expand_aliases\n"
                f"eval {shlex.quote(text)}\n"
                "docs_status=$?\n"
                "{ export -p | grep -v '^declare -x DOCS_STATE'; alias -p; printf 'cd %q\\n' \"$PWD\"; } > \"$DOCS_STATE_OUT\"\n"
                "exit $docs_status\n")

    def environment(self, service=False):
        env = dict(os.environ)
        env.pop("LCM_DEFAULT_URL", None)
        env["DOCS_STATE"] = self.state
        env["DOCS_STATE_OUT"] = os.devnull if service else self.state + ".next"
        return env

    def run(self, line, log):
        with open(log, "w") as out:
            process = subprocess.Popen(["bash", "--norc", "--noprofile", "-c", self.script(line.text)],
                                       cwd=self.root, env=self.environment(), stdin=subprocess.DEVNULL,
                                       stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
            ACTIVE_GROUPS.add(process.pid)
            try:
                code = process.wait(timeout=line.options["timeout"])
                problem = None if code == 0 else f"exit status {code}"
            except subprocess.TimeoutExpired:
                problem = f"did not return within {line.options['timeout']:g} s"
        # Whatever the line left running in its process group is a bug of the line.
        if kill_group(process.pid) and problem is None:
            problem = "left processes running after it returned"
        ACTIVE_GROUPS.discard(process.pid)
        if os.path.exists(self.state + ".next"):
            os.replace(self.state + ".next", self.state)
        return problem

    def start_service(self, kind, line, log):
        if kind == "aldmpd":
            problems = self.stop_services(only="aldmpd")
            if problems:
                return "; ".join(problems)
        out = open(log, "w")
        process = subprocess.Popen(["bash", "--norc", "--noprofile", "-c", self.script(line.text, service=True)],
                                   cwd=self.root, env=self.environment(service=True), stdin=subprocess.DEVNULL,
                                   stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        self.services.append((kind, line, process, log))
        ACTIVE_GROUPS.add(process.pid)
        started = time.monotonic()
        while time.monotonic() < started + 20.0:
            if process.poll() is not None:
                return f"the service exited (status {process.returncode}) instead of running"
            if service_ready(kind, line, log, started):
                return None
            time.sleep(0.1)
        return "the service did not come up within 20 s"

    def stop_services(self, only=None):
        problems = []
        keep = []
        for kind, line, process, log in reversed(self.services):
            if only and kind != only:
                keep.append((kind, line, process, log))
                continue
            ACTIVE_GROUPS.discard(process.pid)
            if process.poll() is not None:
                kill_group(process.pid)
                problems.append(f"{line.where()}: the service had exited (status {process.returncode}) "
                                f"before its block ended:\n{tail(log)}")
                continue
            os.killpg(process.pid, signal.SIGTERM)
            try:
                code = process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                kill_group(process.pid)
                problems.append(f"{line.where()}: the service did not stop within 10 s of SIGTERM")
                continue
            kill_group(process.pid)
            if kind == "aldmpd" and code != 0:
                problems.append(f"{line.where()}: aldmpd exited {code} after SIGTERM:\n{tail(log)}")
        self.services = list(reversed(keep))
        return problems


def service_ready(kind, line, log, started):
    if kind == "aldmpd":  # its start-up line; if that changes, 3 s alive will do
        return "aldmpd: running" in open(log, errors="replace").read() or time.monotonic() - started > 3.0
    if kind == "tcpservice":
        port = int(next((w for w in reversed(words_of(line.text)) if w.isdigit()), "7700"))
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return True
        except OSError:
            return False
    return time.monotonic() - started > 1.0  # others: up once they have run a moment


def kill_group(pgid):
    """SIGKILLs what is left of a process group; True if anything was left."""
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        return False
    return True


def tail(path, count=30):
    try:
        lines = open(path, errors="replace").read().rstrip("\n").split("\n")
    except OSError:
        return ""
    return "\n".join("    | " + line for line in lines[-count:])


def enter_network_namespace():
    """Re-runs this program in a private network namespace with loopback multicast."""
    if os.environ.get("ALDMP_DOCS_IN_NETNS"):
        for command in (["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"]):
            if subprocess.run(command).returncode != 0:
                print(f"docs: '{' '.join(command)}' failed in the namespace", file=sys.stderr)
                sys.exit(1)
        return
    namespace = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--user", "--map-root-user", "--net"]
    if subprocess.run(namespace + ["true"], capture_output=True).returncode != 0:
        print("docs: SKIPPED: cannot create a network namespace (" + " ".join(namespace) + ")")
        sys.exit(SKIP_EXIT)
    env = dict(os.environ, ALDMP_DOCS_IN_NETNS="1")
    os.execvpe(namespace[0], namespace + [sys.executable] + sys.argv, env)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--source", required=True)
    parser.add_argument("--build", required=True)
    parser.add_argument("--work", required=True)
    parser.add_argument("--slow", action="store_true", help="run only the blocks marked slow")
    parser.add_argument("files", nargs="*", help="README.md, docs/x.md (default: all)")
    args = parser.parse_args()
    source = os.path.realpath(args.source)
    files = args.files or ["README.md"] + sorted(
        "docs/" + f for f in os.listdir(os.path.join(source, "docs")) if f.endswith(".md"))
    enter_network_namespace()
    signal.signal(signal.SIGTERM, abort)
    signal.signal(signal.SIGINT, abort)
    os.makedirs(args.work, exist_ok=True)

    # The copies live outside the build tree (they link back to it: inside it, `find -L build`
    # would never end) and go when the test ends; the logs stay in --work.
    copies = tempfile.mkdtemp(prefix="aldmp-docs-")
    try:
        return run_files(files, source, args, copies)
    finally:
        shutil.rmtree(copies, ignore_errors=True)


def run_files(files, source, args, copies):
    failures, ran, skipped = [], 0, []
    readme_state = None
    readme_lines = extract(os.path.join(source, "README.md"), "README.md")
    first_block = readme_lines[0].block if readme_lines else -1
    if "README.md" not in files:
        files = ["README.md"] + files  # the others start from the environment it leaves
    for name in files:
        lines = readme_lines if name == "README.md" else extract(os.path.join(source, name), name)
        work = os.path.join(os.path.abspath(args.work), re.sub(r"[^A-Za-z0-9]+", "_", name))
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        root = os.path.join(copies, os.path.basename(work), "repository")
        make_root(source, args.build, root)
        shell = Shell(root, work, None if name == "README.md" else readme_state)
        block = None
        for index, line in enumerate(lines):
            if line.block != block:
                for problem in shell.stop_services():
                    failures.append(problem)
                block = line.block
            if name == "README.md" and line.block == first_block:
                skipped.append((line, "the README's first command: the precondition (build/release)"))
                continue
            if "not_run" in line.options:
                skipped.append((line, line.options["not_run"]))
                continue
            if re.search(r"(^|[\s/])scripts/test\.sh", line.text):
                skipped.append((line, "runs the test suite, which runs this test"))
                continue
            slow = bool(line.options.get("slow"))
            # The README's other lines always run: they make the environment of the rest.
            if (slow and not args.slow) or (args.slow and not slow and name != "README.md"):
                if not args.slow:
                    skipped.append((line, "slow: run with --slow"))
                continue
            log = os.path.join(work, f"line{index:03d}_{line.number}.log")
            kind = service_kind(line.text)
            begin = time.monotonic()
            problem = shell.start_service(kind, line, log) if kind else shell.run(line, log)
            seconds = time.monotonic() - begin
            ran += 1
            label = f"service ({kind})" if kind else f"{seconds:5.1f} s"
            print(f"docs: {'FAIL' if problem else 'ok  '} {line.where():24s} {label:18s} "
                  f"{line.text.splitlines()[0][:100]}", flush=True)
            if problem:
                failures.append(f"{line.where()}: {problem}\n    $ {line.text}\n{tail(log)}")
        failures.extend(shell.stop_services())
        if name == "README.md":
            with open(shell.state) as f:
                readme_state = "".join(l for l in f if not l.startswith("cd "))
    for line, reason in skipped:
        print(f"docs: skip {line.where():24s} ({reason}) {line.text.splitlines()[0][:80]}")
    not_run_blocks = {(line.file, line.block) for line, _ in skipped if "not_run" in line.options}
    if len(not_run_blocks) > MAX_NOT_RUN_BLOCKS:
        failures.append(f"{len(not_run_blocks)} blocks are marked not run, at most {MAX_NOT_RUN_BLOCKS}: "
                        "make them runnable (ship the files they need, or make an earlier line create them)")
    if ran == 0:
        failures.append("no command line found to run (is the markdown parser broken?)")
    print(f"docs: {ran} lines run, {len(skipped)} not run, {len(failures)} failed")
    for failure in failures:
        print("\nFAILED " + failure)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
