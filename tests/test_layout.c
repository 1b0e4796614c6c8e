/* test_layout.c - the house rules of the source tree (docs/architecture.md),
 * checked on the files themselves, every violation printed:
 *   (a) no source file in core/, simbody_bridge/, muscles/ or meshes/ over
 *       1200 lines;
 *   (b) no function over 150 lines in core/, simbody_bridge/, cli/, muscles/,
 *       meshes/ (counted from the line of its opening brace to the line of
 *       its closing brace);
 *   (c) no file outside core/<m>/ includes a private header of core/<m>/
 *       (any but tlbf_<m>.h); none outside simbody_bridge/ includes one of
 *       its private headers, and its C++ access header tlbf_simbody_cxx.hpp
 *       only from .cpp files of tests/ and benchmarks/;
 *   (d) no cycle in the include graph of the project's headers;
 *   (e) no comment cites an issue number, in core/, cli/, simbody_bridge/,
 *       benchmarks/, tests/;
 *   (f) docs/architecture.md names every folder of core/ and every
 *       top-level folder with sources.
 * Known violations being fixed elsewhere are listed in tests/layout_allow.txt
 * and reported as "allowed for now". The scanner for (b) and (e) is tested
 * first on inline snippets. */
#define _POSIX_C_SOURCE 200809L
#include "tlbf_test_util.h"

#include <ctype.h>
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#define MAX_FILE_LINES 1200
#define MAX_FUNCTION_LINES 150

/* ------------------------------------------------------------ scanner */

/* A brace-depth scanner, hand-written because no packaged C library parses
 * C and C++ for this (libclang would need the exact compile flags of every
 * file and is not among the project's dependencies). It blanks comments,
 * string and character literals and preprocessor lines, then classifies
 * every brace at file, namespace, extern "C" or class level by the text
 * before it: a parameter list makes a function body. */
typedef struct scanned_function {
    char name[128];
    int first_line, last_line; /* of the opening and the closing brace */
} scanned_function;

typedef struct scan_result {
    scanned_function *functions;
    int n_functions;
    int issue_lines[64]; /* lines of comments that cite an issue number */
    int n_issue_lines;
} scan_result;

static int cites_issue(const char *text, size_t len)
{
    for (size_t i = 0; i + 5 <= len; ++i) {
        if (strncasecmp(text + i, "issue", 5) != 0 ||
            (i > 0 && isalnum((unsigned char)text[i - 1])))
            continue;
        size_t j = i + 5;
        if (j < len && (text[j] == 's' || text[j] == 'S')) ++j;
        while (j < len && text[j] == ' ')
            ++j;
        if (j < len && text[j] == '#') ++j;
        if (j < len && isdigit((unsigned char)text[j])) return 1;
    }
    return 0;
}

static void note_comment(scan_result *r, const char *text, size_t len, int line)
{
    if (cites_issue(text, len) && r->n_issue_lines < 64) r->issue_lines[r->n_issue_lines++] = line;
}

/* Line of src[pos]; positions come in increasing order within one text. */
static int line_at(const char *src, size_t pos)
{
    static const char *last_src;
    static size_t last_pos;
    static int last_line;
    if (src != last_src || pos < last_pos) {
        last_src = src;
        last_pos = 0;
        last_line = 1;
    }
    for (; last_pos < pos; ++last_pos)
        last_line += src[last_pos] == '\n';
    return last_line;
}

/* Length of the literal starting at src[i] (a quote), handling escapes and
 * C++ raw strings R"d(...)d" (raw: src[i - 1] == 'R'). */
static size_t literal_length(const char *src, size_t n, size_t i, int raw)
{
    const char quote = src[i];
    if (raw) {
        size_t d = i + 1;
        while (d < n && src[d] != '(')
            ++d;
        char close[24];
        int dl = (int)(d - i - 1);
        if (dl > 16) return 1;
        snprintf(close, sizeof close, ")%.*s\"", dl, src + i + 1);
        const char *end = strstr(src + d, close);
        return end ? (size_t)(end - (src + i)) + strlen(close) : n - i;
    }
    size_t j = i + 1;
    while (j < n && src[j] != quote && src[j] != '\n') {
        if (src[j] == '\\' && j + 1 < n) ++j;
        ++j;
    }
    return j < n ? j - i + 1 : n - i;
}

/* Blank the comment at src[i] in code (newlines kept), noting it; returns
 * the index after it. */
static size_t skip_comment(const char *src, char *code, size_t n, size_t i, scan_result *r)
{
    const int block = src[i + 1] == '*';
    const char *end = block ? strstr(src + i + 2, "*/") : strchr(src + i, '\n');
    size_t len = end ? (size_t)(end - (src + i)) + (block ? 2 : 0) : n - i;
    note_comment(r, src + i, len, line_at(src, i));
    for (size_t k = i; k < i + len; ++k)
        if (code[k] != '\n') code[k] = ' ';
    return i + len;
}

static int comment_starts(const char *src, size_t n, size_t i)
{
    return src[i] == '/' && i + 1 < n && (src[i + 1] == '/' || src[i + 1] == '*');
}

/* A copy of src with comments, literals (their quotes kept) and
 * preprocessor lines blanked, newlines kept; comments go to note_comment. */
static char *blank_source(const char *src, scan_result *r)
{
    const size_t n = strlen(src);
    char *code = malloc(n + 1);
    memcpy(code, src, n + 1);
    int at_line_start = 1;
    for (size_t i = 0; i < n;) {
        char c = src[i];
        if (at_line_start && c == '#') { /* a directive, with its continuations */
            while (i < n && !(src[i] == '\n' && src[i - 1] != '\\')) {
                if (comment_starts(src, n, i)) {
                    i = skip_comment(src, code, n, i, r);
                    continue;
                }
                if (code[i] != '\n') code[i] = ' ';
                ++i;
            }
            continue; /* at the newline: still at a line start */
        }
        if (comment_starts(src, n, i)) {
            i = skip_comment(src, code, n, i, r);
            continue;
        }
        if (c == '"' || (c == '\'' && !(i > 0 && isdigit((unsigned char)src[i - 1])))) {
            int raw = c == '"' && i > 0 && src[i - 1] == 'R' &&
                !(i > 1 && (isalnum((unsigned char)src[i - 2]) || src[i - 2] == '_'));
            size_t len = literal_length(src, n, i, raw);
            for (size_t k = i + 1; k + 1 < i + len; ++k)
                if (code[k] != '\n') code[k] = ' ';
            i += len;
            at_line_start = 0;
            continue;
        }
        if (c == '\n')
            at_line_start = 1;
        else if (!isspace((unsigned char)c))
            at_line_start = 0;
        ++i;
    }
    return code;
}

static int starts_with_word(const char *head, const char *word)
{
    size_t len = strlen(word);
    return strncmp(head, word, len) == 0 && !isalnum((unsigned char)head[len]) && head[len] != '_';
}

static int has_word(const char *head, const char *word)
{
    size_t len = strlen(word);
    for (const char *p = strstr(head, word); p; p = strstr(p + 1, word))
        if ((p == head || !(isalnum((unsigned char)p[-1]) || p[-1] == '_')) &&
            !(isalnum((unsigned char)p[len]) || p[len] == '_'))
            return 1;
    return 0;
}

enum brace_kind { BRACE_FUNCTION, BRACE_SCOPE, BRACE_OTHER };

/* What the brace after `head` (the code since the last ';', '{' or '}',
 * trimmed) opens; for a function, its name. */
static enum brace_kind classify(const char *head, char *name, size_t name_size)
{
    const char *h = head;
    if (starts_with_word(h, "template")) { /* skip template <...> */
        const char *gt = strchr(h, '>');
        h = gt ? gt + 1 : h;
        while (isspace((unsigned char)*h))
            ++h;
    }
    if (has_word(h, "namespace") || (starts_with_word(h, "extern") && !strchr(h, '(')))
        return BRACE_SCOPE;
    if (starts_with_word(h, "typedef")) h += 7;
    while (isspace((unsigned char)*h))
        ++h;
    if (starts_with_word(h, "struct") || starts_with_word(h, "class") ||
        starts_with_word(h, "union"))
        return strchr(h, '(') ? BRACE_OTHER : BRACE_SCOPE;
    const char *paren = NULL;
    int depth = 0;
    for (const char *p = h; *p; ++p) {
        if (*p == '(' && depth++ == 0 && !paren)
            paren = p;
        else if (*p == ')')
            --depth;
        else if (*p == '=' && depth == 0 && !has_word(h, "operator"))
            return BRACE_OTHER; /* an initializer */
    }
    if (!paren || starts_with_word(h, "enum")) return BRACE_OTHER;
    const char *end = paren;
    while (end > h && isspace((unsigned char)end[-1]))
        --end;
    const char *start = end;
    while (start > h &&
           (isalnum((unsigned char)start[-1]) || start[-1] == '_' || start[-1] == ':' ||
            start[-1] == '~'))
        --start;
    snprintf(name, name_size, "%.*s", (int)(end - start), start);
    return name[0] ? BRACE_FUNCTION : BRACE_OTHER;
}

/* Index of the brace matching code[open]. */
static size_t matching_brace(const char *code, size_t n, size_t open)
{
    int depth = 0;
    for (size_t i = open; i < n; ++i) {
        if (code[i] == '{')
            ++depth;
        else if (code[i] == '}' && --depth == 0)
            return i;
    }
    return n;
}

static void add_function(scan_result *r, const char *name, int first, int last)
{
    r->functions = realloc(r->functions, (size_t)(r->n_functions + 1) * sizeof *r->functions);
    scanned_function *f = &r->functions[r->n_functions++];
    snprintf(f->name, sizeof f->name, "%s", name);
    f->first_line = first;
    f->last_line = last;
}

/* Functions (at file, namespace, extern "C" and class level) and
 * issue-citing comments of one source text. */
static void scan_source(const char *src, scan_result *r)
{
    memset(r, 0, sizeof *r);
    char *code = blank_source(src, r);
    const size_t n = strlen(code);
    size_t head_start = 0;
    int line = 1;
    char head[4096], name[128];
    for (size_t i = 0; i < n; ++i) {
        const char c = code[i];
        if (c == '\n') ++line;
        if (c == ';' || c == '}') {
            head_start = i + 1;
        } else if (c == '{') {
            size_t a = head_start, b = i;
            while (a < b && isspace((unsigned char)code[a]))
                ++a;
            while (b > a && isspace((unsigned char)code[b - 1]))
                --b;
            snprintf(head, sizeof head, "%.*s", (int)(b - a), code + a);
            for (char *p = head; *p; ++p)
                if (isspace((unsigned char)*p)) *p = ' ';
            enum brace_kind kind = classify(head, name, sizeof name);
            if (kind != BRACE_SCOPE) { /* skip the block, counting its lines */
                size_t close = matching_brace(code, n, i);
                int first = line;
                for (size_t k = i; k < close && k < n; ++k)
                    line += code[k] == '\n';
                if (kind == BRACE_FUNCTION) add_function(r, name, first, line);
                i = close < n ? close : n - 1;
            }
            head_start = i + 1;
        }
    }
    free(code);
}

/* ------------------------------------------------------ scanner tests */

static void expect_function(const scan_result *r, int k, const char *name, int lines)
{
    assert_true(k < r->n_functions);
    assert_string_equal(r->functions[k].name, name);
    assert_int_equal(r->functions[k].last_line - r->functions[k].first_line + 1, lines);
}

static void test_scanner_c(void **state)
{
    (void)state;
    scan_result r;
    /* braces in strings, characters, comments and directives do not count;
     * struct bodies and initializers are not functions */
    scan_source("#include <stdio.h>\n"
                "#define OPEN {\n"
                "#define OPEN2(x) /* doc */ \\\n"
                "    { {\n"
                "struct point { int x, y; };\n"
                "static const int table[] = {1, 2, 3};\n"
                "static int f(int a,\n"
                "             const char *s)\n"
                "{\n"
                "    const char *t = \"}}{ \\\" }\";\n"
                "    char c = '}', d = '\\'';\n"
                "    /* } { */ // {\n"
                "    if (a) { return 1; }\n"
                "    return c + d + (t != s);\n"
                "}\n"
                "int g(void) { return 0; }\n"
                "typedef struct { int (*cb)(int); } ops;\n"
                "static const ops o = {0};\n"
                "int h(void)\n{\n    return 1'000;\n}\n",
                &r);
    assert_int_equal(r.n_functions, 3);
    expect_function(&r, 0, "f", 7);
    expect_function(&r, 1, "g", 1);
    expect_function(&r, 2, "h", 3);
    assert_int_equal(r.functions[0].first_line, 9);
    assert_int_equal(r.n_issue_lines, 0);
    free(r.functions);
}

static void test_scanner_cpp(void **state)
{
    (void)state;
    scan_result r;
    /* namespaces, extern "C" and class bodies are transparent: their
     * functions are measured; a raw string's braces do not count */
    scan_source("namespace {\n"
                "class A {\n"
                "  public:\n"
                "    int m() const { return 1; }\n"
                "    A &operator=(const A &) = default;\n"
                "};\n"
                "const char *raw = R\"x(}} { )x\";\n"
                "}  // namespace\n"
                "extern \"C\" {\n"
                "int tlbf_k(void)\n"
                "{\n"
                "    auto l = [](int v) { return v; };\n"
                "    return l(0);\n"
                "}\n"
                "}\n"
                "template <typename T> T twice(T v) { return v + v; }\n"
                "int A2::run(int x) noexcept\n{\n    return x;\n}\n",
                &r);
    assert_int_equal(r.n_functions, 4);
    expect_function(&r, 0, "m", 1);
    expect_function(&r, 1, "tlbf_k", 4);
    expect_function(&r, 2, "twice", 1);
    expect_function(&r, 3, "A2::run", 3);
    free(r.functions);
}

static void test_scanner_issue_citations(void **state)
{
    (void)state;
    scan_result r;
    /* comments citing an issue, in any case and with or without '#'; the
     * word alone, a string and "tissue 4" do not count */
    scan_source("/* the fix of issue #12 */\n"
                "int x; // Issue 3 again\n"
                "const char *s = \"issue 4\";\n"
                "/* an issue that\n"
                " * has no number; tissue 4 */\n"
                "/* issues 7 and 8 */\n",
                &r);
    assert_int_equal(r.n_functions, 0);
    assert_int_equal(r.n_issue_lines, 3);
    assert_int_equal(r.issue_lines[0], 1);
    assert_int_equal(r.issue_lines[1], 2);
    assert_int_equal(r.issue_lines[2], 6);
    free(r.functions);
}

/* --------------------------------------------------------- the tree */

typedef struct source_file {
    char path[512]; /* relative to the source dir */
    char *text;
    int lines;
} source_file;

static source_file *files;
static int n_files;

static int is_source_name(const char *name)
{
    const char *dot = strrchr(name, '.');
    return dot &&
        (!strcmp(dot, ".c") || !strcmp(dot, ".h") || !strcmp(dot, ".cpp") || !strcmp(dot, ".hpp"));
}

static int is_build_dir(const char *abs)
{
    char probe[1500];
    snprintf(probe, sizeof probe, "%s/CMakeCache.txt", abs);
    struct stat st;
    return stat(probe, &st) == 0;
}

/* Every .c/.h/.cpp/.hpp under rel, skipping hidden and build folders. */
static void walk(const char *rel)
{
    char abs[1024];
    snprintf(abs, sizeof abs, "%s%s%s", TLBF_SOURCE_DIR, rel[0] ? "/" : "", rel);
    DIR *d = opendir(abs);
    assert_non_null(d);
    for (struct dirent *e; (e = readdir(d));) {
        if (e->d_name[0] == '.' || (!rel[0] && !strncmp(e->d_name, "build", 5))) continue;
        char child_rel[512], child_abs[1400];
        snprintf(child_rel, sizeof child_rel, "%s%s%s", rel, rel[0] ? "/" : "", e->d_name);
        snprintf(child_abs, sizeof child_abs, "%s/%s", abs, e->d_name);
        struct stat st;
        if (stat(child_abs, &st) != 0) continue;
        if (S_ISDIR(st.st_mode)) {
            if (!is_build_dir(child_abs)) walk(child_rel);
        } else if (is_source_name(e->d_name)) {
            files = realloc(files, (size_t)(n_files + 1) * sizeof *files);
            source_file *f = &files[n_files++];
            snprintf(f->path, sizeof f->path, "%s", child_rel);
            f->text = tlbf_test_read_file(child_abs, NULL);
            assert_non_null(f->text);
            f->lines = 0;
            for (const char *p = f->text; *p; ++p)
                f->lines += *p == '\n';
            if (f->text[0] && f->text[strlen(f->text) - 1] != '\n') ++f->lines;
        }
    }
    closedir(d);
}

static int under(const char *path, const char *folder)
{
    size_t len = strlen(folder);
    return strncmp(path, folder, len) == 0 && path[len] == '/';
}

/* 1 if path lies under one of folders[0..n) */
static int under_any(const char *path, const char *const *folders, size_t n)
{
    for (size_t d = 0; d < n; ++d)
        if (under(path, folders[d])) return 1;
    return 0;
}

static const char *base_name(const char *path)
{
    const char *s = strrchr(path, '/');
    return s ? s + 1 : path;
}

/* The allow-list: "<rule> <name>  # why" per line, rule one of file-lines,
 * function-lines (name path:function) or issue-cite (name a path). */
typedef struct allow_entry {
    char rule[32], name[480];
    int used;
} allow_entry;
static allow_entry allow[256];
static int n_allow;

static void read_allow_list(void)
{
    char *text = tlbf_test_read_file(TLBF_SOURCE_DIR "/tests/layout_allow.txt", NULL);
    if (!text) return;
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        char *hash = strchr(line, '#');
        if (hash) *hash = '\0';
        allow_entry e = {0};
        if (sscanf(line, "%31s %479s", e.rule, e.name) == 2 && n_allow < 256) allow[n_allow++] = e;
    }
    free(text);
}

static int allowed(const char *rule, const char *name)
{
    for (int k = 0; k < n_allow; ++k)
        if (!strcmp(allow[k].rule, rule) && !strcmp(allow[k].name, name)) return allow[k].used = 1;
    return 0;
}

/* Print one finding; returns 1 for a violation, 0 when allowed for now. */
static int report(const char *rule, const char *name, const char *what)
{
    if (allowed(rule, name)) {
        print_message("allowed for now (%s): %s\n", rule, what);
        return 0;
    }
    print_error("violation (%s): %s\n", rule, what);
    return 1;
}

static void report_unused_allow_entries(const char *rule)
{
    for (int k = 0; k < n_allow; ++k)
        if (!strcmp(allow[k].rule, rule) && !allow[k].used)
            print_message("note: tests/layout_allow.txt: '%s %s' is no longer needed\n", rule,
                          allow[k].name);
}

static int setup(void **state)
{
    (void)state;
    walk("");
    read_allow_list();
    return n_files > 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    for (int k = 0; k < n_files; ++k)
        free(files[k].text);
    free(files);
    return 0;
}

/* ---------------------------------------------------------- the rules */

static void test_file_lengths(void **state)
{
    (void)state;
    int violations = 0, checked = 0;
    for (int k = 0; k < n_files; ++k) {
        const source_file *f = &files[k];
        static const char *const limited[] = {"core", "simbody_bridge", "muscles", "meshes"};
        if (!under_any(f->path, limited, sizeof limited / sizeof limited[0])) continue;
        ++checked;
        if (f->lines > MAX_FILE_LINES) {
            char what[640];
            snprintf(what, sizeof what, "%s: %d lines > %d", f->path, f->lines, MAX_FILE_LINES);
            violations += report("file-lines", f->path, what);
        }
    }
    report_unused_allow_entries("file-lines");
    print_message("%d files of core/, simbody_bridge/, muscles/ and meshes/ checked\n", checked);
    assert_true(checked > 10);
    if (violations) fail_msg("%d file(s) over %d lines (listed above)", violations, MAX_FILE_LINES);
}

static void test_function_lengths(void **state)
{
    (void)state;
    static const char *const folders[] = {"core", "simbody_bridge", "cli", "muscles", "meshes"};
    int violations = 0, functions = 0;
    for (int k = 0; k < n_files; ++k) {
        const source_file *f = &files[k];
        if (!under_any(f->path, folders, sizeof folders / sizeof folders[0])) continue;
        scan_result r;
        scan_source(f->text, &r);
        for (int i = 0; i < r.n_functions; ++i) {
            const scanned_function *fn = &r.functions[i];
            int lines = fn->last_line - fn->first_line + 1;
            ++functions;
            if (lines <= MAX_FUNCTION_LINES) continue;
            char name[700], what[900];
            snprintf(name, sizeof name, "%s:%s", f->path, fn->name);
            snprintf(what, sizeof what, "%s:%d: function %s has %d lines > %d", f->path,
                     fn->first_line, fn->name, lines, MAX_FUNCTION_LINES);
            violations += report("function-lines", name, what);
        }
        free(r.functions);
    }
    report_unused_allow_entries("function-lines");
    print_message("%d functions checked\n", functions);
    assert_true(functions > 100);
    if (violations)
        fail_msg("%d function(s) over %d lines (listed above)", violations, MAX_FUNCTION_LINES);
}

/* The name in a line `#include "name"` or `#include <name>`, or NULL. */
static const char *include_name(const char *line, char *buf, size_t size)
{
    while (*line == ' ' || *line == '\t')
        ++line;
    if (*line++ != '#') return NULL;
    while (*line == ' ' || *line == '\t')
        ++line;
    if (strncmp(line, "include", 7) != 0) return NULL;
    line += 7;
    while (*line == ' ' || *line == '\t')
        ++line;
    if (*line != '"' && *line != '<') return NULL;
    const char close = *line == '"' ? '"' : '>';
    const char *end = strchr(line + 1, close);
    if (!end || (size_t)(end - line) >= size) return NULL;
    snprintf(buf, size, "%.*s", (int)(end - line - 1), line + 1);
    return buf;
}

/* The project header an include names (by file name, preferring the
 * including file's folder), or -1 for a system header. */
static int resolve_include(const source_file *from, const char *name)
{
    int found = -1;
    const char *bn = base_name(name);
    size_t dir_len = (size_t)(base_name(from->path) - from->path);
    for (int k = 0; k < n_files; ++k) {
        if (strcmp(base_name(files[k].path), bn) != 0) continue;
        if (!strncmp(files[k].path, from->path, dir_len) && !strchr(files[k].path + dir_len, '/'))
            return k;
        if (found < 0) found = k;
    }
    return found;
}

/* Why `from` may not include `header`, or NULL when it may. */
static const char *private_include(const char *from, const char *header, char *why, size_t size)
{
    /* muscles/ and meshes/: one public header each; below core, they see
     * nothing of core but tlbf_base.h (docs/architecture.md). */
    static const char *const leaf_modules[][2] = {{"muscles", "tlbf_muscle.h"},
                                                  {"meshes", "tlbf_mesh.h"}};
    for (size_t k = 0; k < sizeof leaf_modules / sizeof leaf_modules[0]; ++k) {
        const char *folder = leaf_modules[k][0], *public_header = leaf_modules[k][1];
        if (under(header, folder) && !under(from, folder) &&
            strcmp(base_name(header), public_header)) {
            snprintf(why, size, "private header of %s/ (its public header is %s)", folder,
                     public_header);
            return why;
        }
        if (under(from, folder) && under(header, "core") &&
            strcmp(base_name(header), "tlbf_base.h")) {
            snprintf(why, size, "%s/ may include only tlbf_base.h from core/", folder);
            return why;
        }
    }
    if (under(header, "core")) {
        char module[128], public_header[160];
        if (sscanf(header, "core/%127[^/]/", module) != 1) return NULL;
        snprintf(public_header, sizeof public_header, "tlbf_%s.h", module);
        char folder[160];
        snprintf(folder, sizeof folder, "core/%s", module);
        if (under(from, folder) || !strcmp(base_name(header), public_header)) return NULL;
        snprintf(why, size, "private header of core/%s/ (its public header is %s)", module,
                 public_header);
        return why;
    }
    if (under(header, "simbody_bridge") && !under(from, "simbody_bridge")) {
        const char *bn = base_name(header);
        if (!strcmp(bn, "tlbf_simbody.h")) return NULL;
        const char *dot = strrchr(from, '.');
        if (!strcmp(bn, "tlbf_simbody_cxx.hpp") && dot && !strcmp(dot, ".cpp") &&
            (under(from, "tests") || under(from, "benchmarks")))
            return NULL;
        snprintf(why, size, "%s",
                 !strcmp(bn, "tlbf_simbody_cxx.hpp")
                     ? "the C++ access header, for .cpp tests and benchmarks only"
                     : "private header of simbody_bridge/");
        return why;
    }
    return NULL;
}

/* The include rule on names: (includer, header, allowed?) */
static void test_private_include_rule(void **state)
{
    (void)state;
    static const struct {
        const char *from, *header;
        int ok;
    } cases[] = {
        {"cli/cmd_qpsolve.c", "core/qp/qp_internal.h", 0},
        {"core/qp/qp_sphere.c", "core/qp/qp_internal.h", 1},
        {"core/control/control.c", "core/qp/tlbf_qp.h", 1},
        {"tests/test_qp.c", "core/qp/qp_internal.h", 0},
        {"core/dynamics/system.c", "simbody_bridge/tlbf_simbody.h", 1},
        {"core/dynamics/muscle_set.c", "muscles/tlbf_muscle.h", 1},
        {"core/dynamics/muscle_set.c", "muscles/wrap_internal.h", 0},
        {"muscles/wrap_sphere.c", "muscles/wrap_internal.h", 1},
        {"muscles/wrap_sphere.c", "core/base/tlbf_base.h", 1},
        {"muscles/wrap_sphere.c", "core/model/tlbf_model.h", 0},
        {"meshes/mesh_read.c", "core/dynamics/tlbf_dynamics.h", 0},
        {"core/dynamics/system.c", "simbody_bridge/bridge_internal.hpp", 0},
        {"simbody_bridge/b.cpp", "simbody_bridge/bridge_internal.hpp", 1},
        {"tests/test_bridge_reference.cpp", "simbody_bridge/tlbf_simbody_cxx.hpp", 1},
        {"benchmarks/dynamics/bench_dynamics.cpp", "simbody_bridge/tlbf_simbody_cxx.hpp", 1},
        {"tests/test_bridge.c", "simbody_bridge/tlbf_simbody_cxx.hpp", 0},
        {"cli/x.cpp", "simbody_bridge/tlbf_simbody_cxx.hpp", 0},
    };
    char why[512];
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        const char *r = private_include(cases[k].from, cases[k].header, why, sizeof why);
        if ((r == NULL) != cases[k].ok)
            fail_msg("%s including %s: expected %s, got %s", cases[k].from, cases[k].header,
                     cases[k].ok ? "allowed" : "a violation", r ? r : "allowed");
    }
}

static void test_private_headers(void **state)
{
    (void)state;
    int violations = 0, includes = 0;
    for (int k = 0; k < n_files; ++k) {
        int line_no = 0;
        for (const char *line = files[k].text; line && *line; ++line_no) {
            char name[256], why[512];
            const char *next = strchr(line, '\n');
            char one[512];
            snprintf(one, sizeof one, "%.*s", next ? (int)(next - line) : (int)strlen(line), line);
            line = next ? next + 1 : NULL;
            if (!include_name(one, name, sizeof name)) continue;
            int h = resolve_include(&files[k], name);
            if (h < 0) continue;
            ++includes;
            if (private_include(files[k].path, files[h].path, why, sizeof why)) {
                print_error("violation: %s:%d includes %s: %s\n", files[k].path, line_no + 1,
                            files[h].path, why);
                ++violations;
            }
        }
    }
    print_message("%d includes of project headers checked\n", includes);
    assert_true(includes > 50);
    if (violations) fail_msg("%d include(s) of private headers (listed above)", violations);
}

static int print_cycles = 1; /* off for the search's own test */

/* Depth-first search for a cycle through `k`; prints each one found. */
static int find_cycles(int k, int *color, int *stack, int depth, int **edges, const int *n_edges)
{
    int cycles = 0;
    color[k] = 1;
    stack[depth] = k;
    for (int e = 0; e < n_edges[k]; ++e) {
        int h = edges[k][e];
        if (color[h] == 1 && !print_cycles) {
            ++cycles;
        } else if (color[h] == 1) {
            print_error("violation: include cycle:");
            int from = depth;
            while (stack[from] != h)
                --from;
            for (int s = from; s <= depth; ++s)
                print_error(" %s ->", files[stack[s]].path);
            print_error(" %s\n", files[h].path);
            ++cycles;
        } else if (color[h] == 0) {
            cycles += find_cycles(h, color, stack, depth + 1, edges, n_edges);
        }
    }
    color[k] = 2;
    return cycles;
}

/* The include graph: edges[k] lists the project headers file k includes. */
static void include_graph(int **edges, int *n_edges)
{
    for (int k = 0; k < n_files; ++k) {
        edges[k] = NULL;
        n_edges[k] = 0;
        for (const char *line = files[k].text; line && *line;) {
            const char *next = strchr(line, '\n');
            char one[512], name[256];
            snprintf(one, sizeof one, "%.*s", next ? (int)(next - line) : (int)strlen(line), line);
            line = next ? next + 1 : NULL;
            int h = include_name(one, name, sizeof name) ? resolve_include(&files[k], name) : -1;
            if (h < 0 || h == k) continue;
            edges[k] = realloc(edges[k], (size_t)(n_edges[k] + 1) * sizeof **edges);
            edges[k][n_edges[k]++] = h;
        }
    }
}

/* The cycle search on a made-up graph: 0 -> 1 -> 2 -> 0 and 3 -> 1 is one
 * cycle; without the edge 2 -> 0 there is none. */
static void test_cycle_search(void **state)
{
    (void)state;
    assert_true(n_files >= 4);
    int e0[] = {1}, e1[] = {2}, e2[] = {0}, e3[] = {1};
    int *edges[4] = {e0, e1, e2, e3}, n_edges[4] = {1, 1, 1, 1};
    int color[4] = {0}, stack[5];
    int cycles = 0;
    print_cycles = 0;
    for (int k = 0; k < 4; ++k)
        if (color[k] == 0) cycles += find_cycles(k, color, stack, 0, edges, n_edges);
    assert_int_equal(cycles, 1);
    n_edges[2] = 0;
    memset(color, 0, sizeof color);
    cycles = 0;
    for (int k = 0; k < 4; ++k)
        if (color[k] == 0) cycles += find_cycles(k, color, stack, 0, edges, n_edges);
    print_cycles = 1;
    assert_int_equal(cycles, 0);
}

static void test_include_cycles(void **state)
{
    (void)state;
    int **edges = calloc((size_t)n_files, sizeof *edges);
    int *n_edges = calloc((size_t)n_files, sizeof *n_edges);
    int *color = calloc((size_t)n_files, sizeof *color);
    int *stack = calloc((size_t)n_files + 1, sizeof *stack);
    include_graph(edges, n_edges);
    int cycles = 0;
    for (int k = 0; k < n_files; ++k)
        if (color[k] == 0) cycles += find_cycles(k, color, stack, 0, edges, n_edges);
    for (int k = 0; k < n_files; ++k)
        free(edges[k]);
    free(edges);
    free(n_edges);
    free(color);
    free(stack);
    if (cycles) fail_msg("%d include cycle(s) (listed above)", cycles);
}

static void test_issue_citations(void **state)
{
    (void)state;
    static const char *const folders[] = {"core", "cli", "simbody_bridge", "benchmarks", "tests"};
    int violations = 0;
    for (int k = 0; k < n_files; ++k) {
        const source_file *f = &files[k];
        if (!under_any(f->path, folders, sizeof folders / sizeof folders[0])) continue;
        scan_result r;
        scan_source(f->text, &r);
        for (int i = 0; i < r.n_issue_lines; ++i) {
            char what[640];
            snprintf(what, sizeof what, "%s:%d: a comment cites an issue number", f->path,
                     r.issue_lines[i]);
            violations += report("issue-cite", f->path, what);
        }
        free(r.functions);
    }
    report_unused_allow_entries("issue-cite");
    if (violations) fail_msg("%d comment(s) citing issue numbers (listed above)", violations);
}

static int folder_has_sources(const char *folder)
{
    for (int k = 0; k < n_files; ++k)
        if (under(files[k].path, folder)) return 1;
    return 0;
}

static void test_architecture_doc(void **state)
{
    (void)state;
    char *doc = tlbf_test_read_file(TLBF_SOURCE_DIR "/docs/architecture.md", NULL);
    assert_non_null(doc);
    int missing = 0, folders = 0;
    /* every top-level folder with sources, and every folder of core/ */
    char seen[64][128];
    int n_seen = 0;
    for (int k = 0; k < n_files; ++k) {
        char folder[128] = "";
        const char *slash = strchr(files[k].path, '/');
        if (!slash) continue;
        if (under(files[k].path, "core")) {
            const char *second = strchr(slash + 1, '/');
            if (!second) continue;
            snprintf(folder, sizeof folder, "%.*s", (int)(second - files[k].path), files[k].path);
        } else {
            snprintf(folder, sizeof folder, "%.*s", (int)(slash - files[k].path), files[k].path);
        }
        int dup = 0;
        for (int s = 0; s < n_seen; ++s)
            dup |= !strcmp(seen[s], folder);
        if (dup || n_seen == 64 || !folder_has_sources(folder)) continue;
        snprintf(seen[n_seen++], sizeof seen[0], "%s", folder);
        ++folders;
        char mention[140];
        snprintf(mention, sizeof mention, "%s/", folder);
        if (!strstr(doc, mention)) {
            print_error("violation: docs/architecture.md does not mention %s\n", mention);
            ++missing;
        }
    }
    free(doc);
    print_message("%d folders checked against docs/architecture.md\n", folders);
    assert_true(folders >= 8); /* cli, tests, benchmarks, simbody_bridge, core/ x 6 */
    if (missing) fail_msg("%d folder(s) missing from docs/architecture.md (listed above)", missing);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scanner_c),
        cmocka_unit_test(test_scanner_cpp),
        cmocka_unit_test(test_scanner_issue_citations),
        cmocka_unit_test(test_file_lengths),
        cmocka_unit_test(test_function_lengths),
        cmocka_unit_test(test_private_include_rule),
        cmocka_unit_test(test_private_headers),
        cmocka_unit_test(test_cycle_search),
        cmocka_unit_test(test_include_cycles),
        cmocka_unit_test(test_issue_citations),
        cmocka_unit_test(test_architecture_doc),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
