#pragma once
// `aldmp send` and `aldmp echo`: the command-line LCM client of aldmpd (docs/daemon.md).
// argv[0] is the subcommand name ("send" or "echo"). They return the exit code (0 ok,
// 1 rejected or no answer, 2 usage) and throw aldmp::cli::UsageError or aldmp::Error, which
// the tool's main turns into a message.

// aldmp send start NAME [--start Y0] [--goal G] | goal G | pause | resume | stop | speed K |
//            seek PHASE | seek --arc-length S     [--lcm-url URL] [--sequence N] ...
// With --pose, start and goal send lcmt_pose_target (poses x,y,z,qw,qx,qy,qz, checked first).
// Learns the next sequence number from the daemon's status, sends, and waits for the
// acknowledgement: prints "accepted" or "rejected: <reason>".
int aldmp_send_main(int argc, char** argv);

// aldmp echo [--channel C] [--count N] [--timeout S] [--lcm-url URL]
// One JSON object per message and line (setpoints, pose setpoints, status, commands: any
// aldmp type).
int aldmp_echo_main(int argc, char** argv);

// aldmp keygen -o FILE [--key-id N] [--force]
// A new random key for authenticated commands, in FILE with mode 0600 (atomic; an existing
// file is kept unless --force).
int aldmp_keygen_main(int argc, char** argv);
