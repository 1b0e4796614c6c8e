/* bridge_common.cpp - the helpers every bridge file uses: error messages
 * (including the translation of Simbody's exceptions), the console guard,
 * argument checks and small copies. Calls nothing else of the bridge. */
#include "bridge_internal.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <mutex>
#include <new>

namespace tlbf_bridge {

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
        std::string line = text.substr(begin, end == std::string::npos ? std::string::npos
                                                                        : end - begin);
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
        if (line.size() > max)
            line = line.substr(0, max - 3) + "...";
        return line;
    }
}

int fail_exception(tlbf_error *err, const char *where, const std::string &doing,
                   const std::exception &e)
{
    (void)doing;
    if (dynamic_cast<const std::bad_alloc *>(&e))
        return fail(err, TLBF_ENOMEM, "%s: out of memory", where);
    return fail(err, TLBF_ESIMBODY, "%s: Simbody: %s", where, e.what());
}

/* =========================================================== console */

/* Simbody (CablePath in particular) writes to std::cout; nothing in tlbf is
 * C++ besides this bridge, so the streams are muted once, process-wide
 * (badbit makes every insertion a cheap no-op). Thread-safe through
 * call_once. */
void silence_console()
{
    static std::once_flag once;
    std::call_once(once, [] {
        std::cout.setstate(std::ios::badbit);
        std::cerr.setstate(std::ios::badbit);
        std::clog.setstate(std::ios::badbit);
    });
}

/* ========================================================= arguments */

bool finite3(const double v[3])
{
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

std::string body_label(const tlbf_sb_model *m, int body)
{
    if (m && body >= 0 && body < m->nb)
        return "body '" + m->names[(size_t)body] + "'";
    return "body " + std::to_string(body);
}

int check_model_state(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                      tlbf_error *err)
{
    if (!m || !s)
        return fail(err, TLBF_EINVAL, "%s: NULL model or state", where);
    if (!s->cur)
        return fail(err, TLBF_EINVAL,
                    "%s: the state is a callback view used outside its callback", where);
    return TLBF_OK;
}

int check_body(const tlbf_sb_model *m, int body, const char *where, tlbf_error *err)
{
    if (body < 0 || body >= m->nb)
        return fail(err, TLBF_EINVAL, "%s: body index %d out of range (0..%d)", where, body,
                    m->nb - 1);
    return TLBF_OK;
}

int check_query(const tlbf_sb_model *m, const tlbf_sb_state *s, const void *out,
                const char *where, tlbf_error *err)
{
    const int rc = check_model_state(m, s, where, err);
    if (rc)
        return rc;
    if (!out)
        return fail(err, TLBF_EINVAL, "%s: NULL output", where);
    return TLBF_OK;
}

int check_writable(const tlbf_sb_model *m, const tlbf_sb_state *s, const char *where,
                   tlbf_error *err)
{
    const int rc = check_model_state(m, s, where, err);
    if (rc)
        return rc;
    if (s->view)
        return fail(err, TLBF_EINVAL,
                    "%s: the state passed to a force callback is read-only", where);
    return TLBF_OK;
}

int check_input(const double *v, int n, const char *name, const char *where, tlbf_error *err)
{
    if (n && !v)
        return fail(err, TLBF_EINVAL, "%s: NULL %s", where, name);
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i]))
            return fail(err, TLBF_ENUMERIC, "%s: %s[%d] is %g (not finite)", where, name, i,
                        v[i]);
    return TLBF_OK;
}

void realize(const tlbf_sb_model *m, const tlbf_sb_state *s, Stage stage)
{
    if (s->st().getSystemStage() < stage)
        m->sys.realize(s->st(), stage);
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
