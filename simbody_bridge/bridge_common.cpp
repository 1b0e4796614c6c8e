/* bridge_common.cpp - the helpers every bridge file uses: error messages
 * (including the translation of Simbody's exceptions), the console guard,
 * argument checks and small copies. Calls nothing else of the bridge. */
#include "bridge_internal.hpp"

#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <mutex>
#include <streambuf>
#include <new>

namespace tlbf_bridge
{

/* ============================================================ errors */

int fail(tlbf_error *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        err->code = code;
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return code;
}

std::string simbody_first_line(const std::exception &e, size_t max)
{
    /* SimTK::Exception::Base::what() starts with "SimTK Exception thrown at
     * <file>:<line>:" and then the text; getMessageText() is the text only. */
    const auto *simtk = dynamic_cast<const SimTK::Exception::Base *>(&e);
    std::string text = simtk ? simtk->getMessageText() : std::string(e.what());
    size_t begin = 0;
    for (;;) {
        while (begin < text.size() && std::isspace((unsigned char)text[begin]))
            ++begin;
        const size_t end = text.find('\n', begin);
        std::string line =
            text.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
        while (!line.empty() && std::isspace((unsigned char)line.back()))
            line.pop_back();
        /* skip Simbody's location headers if getMessageText() was not there */
        if (line.rfind("SimTK Exception thrown at", 0) == 0 && end != std::string::npos) {
            begin = end + 1;
            continue;
        }
        if (line.rfind("Error detected by ", 0) == 0 && end != std::string::npos &&
            line.back() == ':') {
            begin = end + 1;
            continue;
        }
        if (line.size() > max) line = line.substr(0, max - 3) + "...";
        return line;
    }
}

int fail_exception(tlbf_error *err, const char *where, const std::string &doing,
                   const std::exception &e, const std::string &cause)
{
    if (dynamic_cast<const std::bad_alloc *>(&e))
        return fail(err, TLBF_ENOMEM, "%s: %s failed: out of memory", where, doing.c_str());
    const std::string line = simbody_first_line(e);
    if (!cause.empty())
        return fail(err, TLBF_ESIMBODY, "%s: %s failed: %s (Simbody: %s)", where, doing.c_str(),
                    cause.c_str(), line.c_str());
    return fail(err, TLBF_ESIMBODY, "%s: %s failed (Simbody: %s)", where, doing.c_str(),
                line.c_str());
}

/* =========================================================== console */

namespace
{

/* Discards everything and reports success, so muted output costs little and
 * never sets a stream's error flags (which could throw for a caller who
 * enabled stream exceptions). */
class NullBuffer : public std::streambuf
{
  protected:
    int overflow(int c) override { return traits_type::not_eof(c); }
    std::streamsize xsputn(const char *, std::streamsize n) override { return n; }
};

struct Console {
    std::mutex mutex;          /* held while the buffers are swapped */
    std::atomic<int> depth{0}; /* guards alive, all threads */
    NullBuffer sink;
    std::streambuf *saved[3] = {nullptr, nullptr, nullptr};
    std::ios::iostate state[3] = {};
};

Console &console()
{
    static Console c;
    return c;
}

std::ostream *const streams[3] = {&std::cout, &std::cerr, &std::clog};

void mute(Console &c)
{
    for (int i = 0; i < 3; ++i) {
        c.state[i] = streams[i]->rdstate();
        c.saved[i] = streams[i]->rdbuf(&c.sink);
    }
}

void unmute(Console &c)
{
    for (int i = 0; i < 3; ++i) {
        streams[i]->rdbuf(c.saved[i]);
        try {
            streams[i]->clear(c.state[i]);
        } catch (...) { /* the caller's own exception mask; keep the flags quiet */
        }
    }
}

/* First one in (depth 0 -> 1) mutes under the mutex; others only count. */
void enter()
{
    Console &c = console();
    for (;;) {
        int d = c.depth.load();
        if (d > 0) {
            if (c.depth.compare_exchange_weak(d, d + 1)) return;
            continue;
        }
        std::lock_guard<std::mutex> lock(c.mutex);
        if (c.depth.load() == 0) {
            mute(c);
            c.depth.store(1);
        } else {
            c.depth.fetch_add(1);
        }
        return;
    }
}

/* Last one out (depth 1 -> 0) restores under the mutex; an entrant that sees
 * depth 0 waits on the mutex until the restore is done. */
void leave()
{
    Console &c = console();
    for (;;) {
        int d = c.depth.load();
        if (d <= 0) return; /* unbalanced (cannot happen): never spin */
        if (d > 1) {
            if (c.depth.compare_exchange_weak(d, d - 1)) return;
            continue;
        }
        std::lock_guard<std::mutex> lock(c.mutex);
        int one = 1;
        if (c.depth.compare_exchange_strong(one, 0)) {
            unmute(c);
            return;
        }
    }
}

} // namespace

QuietConsole::QuietConsole()
{
    enter();
}
QuietConsole::~QuietConsole()
{
    leave();
}
QuietConsole::Pause::Pause()
{
    leave();
}
QuietConsole::Pause::~Pause()
{
    enter();
}

/* ========================================================= arguments */

bool finite3(const double v[3])
{
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

std::string body_label(const tlbf_sb_model *m, int body)
{
    if (m && body >= 0 && body < m->nb) return "body '" + m->names[(size_t)body] + "'";
    return "body " + std::to_string(body);
}

std::string coordinate_label(const tlbf_sb_model *m, int q)
{
    std::string label = "coordinate " + std::to_string(q);
    for (int b = 1; m && b < m->nb; ++b)
        if (q >= m->first_q[(size_t)b] && q < m->first_q[(size_t)b] + m->body_nq[(size_t)b])
            return label + " (joint of " + body_label(m, b) + ")";
    return label;
}

std::string format(const char *fmt, ...)
{
    char buf[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    return buf;
}

int check_model_state(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                      tlbf_error *err)
{
    if (!m || !s) return fail(err, TLBF_EINVAL, "%s: NULL model or state", where);
    if (!s->cur)
        return fail(err, TLBF_EINVAL, "%s: the state is a callback view used outside its callback",
                    where);
    return TLBF_OK;
}

int check_body(const tlbf_sb_model *m, int body, const char *where, tlbf_error *err)
{
    if (body < 0 || body >= m->nb)
        return fail(err, TLBF_EINVAL, "%s: body index %d out of range (0..%d)", where, body,
                    m->nb - 1);
    return TLBF_OK;
}

int check_query(const tlbf_sb_model *m, const tlbf_sb_state *s, const void *out, const char *where,
                tlbf_error *err)
{
    const int rc = check_model_state(m, s, where, err);
    if (rc) return rc;
    if (!out) return fail(err, TLBF_EINVAL, "%s: NULL output", where);
    return TLBF_OK;
}

int check_writable(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                   tlbf_error *err)
{
    const int rc = check_model_state(m, s, where, err);
    if (rc) return rc;
    if (s->view)
        return fail(err, TLBF_EINVAL, "%s: the state passed to a force callback is read-only",
                    where);
    return TLBF_OK;
}

int check_input(const double *v, int n, const char *name, const char *where, tlbf_error *err)
{
    if (n && !v) return fail(err, TLBF_EINVAL, "%s: NULL %s", where, name);
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i]))
            return fail(err, TLBF_ENUMERIC, "%s: %s[%d] is %g (not finite)", where, name, i, v[i]);
    return TLBF_OK;
}

void realize(const tlbf_sb_model *m, const tlbf_sb_state *s, Stage stage)
{
    if (s->st().getSystemStage() < stage) m->sys.realize(s->st(), stage);
}

void copy_out(const Matrix &A, double *out)
{
    const int r = A.nrow(), c = A.ncol();
    for (int j = 0; j < c; ++j)
        for (int i = 0; i < r; ++i)
            out[i + (size_t)r * j] = A(i, j);
}

void copy_out(const Vector &v, int n, double *out)
{
    for (int i = 0; i < n; ++i)
        out[i] = v[i];
}

} // namespace tlbf_bridge
