/* setup_args.h - `--setup FILE` of `tlbf so`, `forward` and `invdyn`: an OpenSim
 * tool's setup file (tlbf_setup_read) gives what the command line leaves unset;
 * the command line always wins (docs/cli.md, "OpenSim setup files"). */
#ifndef TLBF_SETUP_ARGS_H
#define TLBF_SETUP_ARGS_H

#include "cli.h"
#include "tlbf_model.h"

typedef struct tlbf_cli_setup {
    tlbf_setup s;
    const char *path;    /* as given */
    const char *cmd;     /* "so", for messages */
    char numbers[8][32]; /* option values written from the setup's numbers */
    int n_numbers;
    char taken[1024]; /* what came from the setup, for the note */
} tlbf_cli_setup;

/* Read the setup at path for command cmd, which runs the setups of tool `want`.
 * Prints the error and returns TLBF_EXIT_FAIL or TLBF_EXIT_USAGE; 0 on success. */
int tlbf_cli_setup_read(const char *path, tlbf_setup_tool want, const char *cmd,
                        tlbf_cli_setup *cs);

/* When *slot (a positional file or an option's value) is unset, the setup's file f:
 * it must be named and exist, else the error says where it was looked for and that
 * `what` (e.g. "MODEL", "--controls FILE") on the command line replaces it. Returns
 * 0 or an exit status (the error printed). */
int tlbf_cli_setup_file(tlbf_cli_setup *cs, const char **slot, const tlbf_setup_file *f,
                        const char *what);

/* When opt is unset and v is finite, opt gets v (as text, round-trip). */
void tlbf_cli_setup_number(tlbf_cli_setup *cs, tlbf_cli_option *opt, double v);

/* When opt is unset, it gets value (a string that outlives the options), the reason
 * going into the note. */
void tlbf_cli_setup_value(tlbf_cli_setup *cs, tlbf_cli_option *opt, const char *value,
                          const char *why);

/* The setup was written by OpenSim 2 (<OpenSimDocument Version> below 30000): the
 * run it records is OpenSim 2's. */
int tlbf_cli_setup_is_opensim2(const tlbf_cli_setup *cs);

/* When the flag opt is unset and set is 1, opt is set. */
void tlbf_cli_setup_flag(tlbf_cli_setup *cs, tlbf_cli_option *opt, int set);

/* The note saying what the setup gave ("so: from setup FILE: --lowpass 6, ..."). */
void tlbf_cli_setup_note(const tlbf_cli_setup *cs);

#endif
