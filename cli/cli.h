/* cli.h - shared pieces of the tlbf command: the subcommand signature, the
 * error printer and a small option parser. Each subcommand lives in
 * cli/cmd_<name>.c and exports int tlbf_cmd_<name>(int argc, char **argv),
 * where argv[0] is the subcommand's name. It returns the process exit code:
 * 0 success, 1 a check failed or the input was bad, 2 usage error. */
#ifndef TLBF_CLI_H
#define TLBF_CLI_H

#include "tlbf_base.h"

#define TLBF_EXIT_OK 0
#define TLBF_EXIT_FAIL 1
#define TLBF_EXIT_USAGE 2

/* "tlbf: error: <message>\n" on stderr; returns TLBF_EXIT_FAIL. */
int tlbf_cli_error(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;
/* Prints err's message the same way; returns TLBF_EXIT_FAIL. */
int tlbf_cli_report(const tlbf_error *err);
/* "tlbf: note: <message>\n" on stderr. */
void tlbf_cli_note(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;

/* Options: a table of long names; flags take no value. */
typedef struct tlbf_cli_option {
    const char *name; /* "--json" */
    int takes_value;
    const char *value; /* filled: the value, or "1" for a present flag, NULL if absent */
} tlbf_cli_option;

/* Parse argv[1..argc): fills options and collects positional arguments into
 * positional[0..*n_positional) (at most max_positional). Unknown options and
 * missing values print an error naming them and return TLBF_EXIT_USAGE;
 * "--help"/"-h" returns -1 so the caller prints its help. */
int tlbf_cli_parse(int argc, char **argv, tlbf_cli_option *options, int n_options,
                   const char **positional, int max_positional, int *n_positional);

/* The start every subcommand shares: tlbf_cli_parse, then help() on
 * "--help"/"-h" (exit 0; help may be NULL to print nothing; after help, the
 * command's tlbf_cli_example), then, when
 * expected_args_message is not NULL, a check that min_pos..max_pos positional
 * arguments were given (else it prints the message as an error, exit 2).
 * Returns 1 when the command should stop and return *exit_code, 0 to go on.
 * Call site:
 *   if (tlbf_cli_begin(argc, argv, o, n, pos, 1, 1, &npos, help, "x: expected ...", &code))
 *       return code; */
int tlbf_cli_begin(int argc, char **argv, tlbf_cli_option *options, int n_options,
                   const char **positional, int min_pos, int max_pos, int *n_positional,
                   void (*help)(void), const char *expected_args_message, int *exit_code);

/* The worked example `tlbf <command> --help` ends with (one command line
 * that runs from the project's root), or NULL. tlbf_cli_begin prints it
 * after help(). */
const char *tlbf_cli_example(const char *command);

/* Strict number parsing for option values; print an error on failure. */
int tlbf_cli_double(const char *option, const char *text, double *value);
int tlbf_cli_int(const char *option, const char *text, long *value);

/* mkdir -p: dir and its missing parents; 0, or -1 with errno set. */
int tlbf_cli_make_dirs(const char *dir);

/* Root of the source tree (models/ lives there), for `tlbf demo`. */
const char *tlbf_cli_source_dir(void);

#endif
