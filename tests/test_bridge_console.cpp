/* test_bridge_console.cpp - the bridge mutes the C++ console only while it is
 * inside Simbody: after every call std::cout, std::cerr and std::clog have
 * their own buffers and flags back (also after two threads used the bridge at
 * once, and with stream exceptions enabled), and the user's force callback
 * runs with the real streams (docs/bridge.md, "Errors and output"). */
#include "tlbf_simbody_cxx.hpp"

#include "test_bridge_models.h"

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
extern "C" {
#include <cmocka.h> /* neither has C++ guards of its own */
#include "tlbf_test_util.h"
}

#include <iostream>
#include <sstream>
#include <string>
#include <thread>

namespace
{

/* Redirects a stream into a string for the scope of a test. */
struct Capture {
    std::ostream &os;
    std::ostringstream text;
    std::streambuf *previous;
    explicit Capture(std::ostream &o) : os(o), previous(o.rdbuf(text.rdbuf())) {}
    ~Capture() { os.rdbuf(previous); }
};

struct CallbackSeen {
    std::streambuf *expected;
    int calls = 0, real_stream = 0;
};

int force_writing_to_cout(void *user, const tlbf_sb_model *m, tlbf_sb_state *view, double *tau)
{
    CallbackSeen *seen = static_cast<CallbackSeen *>(user);
    ++seen->calls;
    if (std::cout.rdbuf() == seen->expected) ++seen->real_stream;
    std::cout << "x";
    double M[13 * 13];
    tlbf_error err{};
    /* a nested bridge call from inside the callback */
    if (tlbf_sb_mass_matrix(m, view, M, &err) != 0) return TLBF_EINVAL;
    tau[0] = 0.1;
    return 0;
}

tlbf_sb_model *chain(tlbf_sb_state **s)
{
    tlbf_sb_model *m = nullptr;
    tlbf_error err{};
    assert_int_equal(bm_build_chain13(2, &m, &err), 0);
    assert_int_equal(tlbf_sb_state_create(m, s, &err), 0);
    return m;
}

} // namespace

static void test_streams_restored_after_calls(void **state)
{
    (void)state;
    Capture out(std::cout), err_stream(std::cerr), log(std::clog);
    tlbf_sb_state *s = nullptr;
    tlbf_sb_model *m = chain(&s);
    double M[13 * 13];
    tlbf_error err{};
    assert_int_equal(tlbf_sb_mass_matrix(m, s, M, &err), 0);
    std::cout << "after";
    std::cerr << "after";
    std::clog << "after";
    assert_true(std::cout.rdbuf() == out.text.rdbuf());
    assert_true(std::cerr.rdbuf() == err_stream.text.rdbuf());
    assert_true(std::clog.rdbuf() == log.text.rdbuf());
    assert_string_equal(out.text.str().c_str(), "after");
    assert_string_equal(err_stream.text.str().c_str(), "after");
    assert_string_equal(log.text.str().c_str(), "after");
    /* the caller's own flags survive a bridge call */
    std::cout.setstate(std::ios::failbit);
    assert_int_equal(tlbf_sb_mass_matrix(m, s, M, &err), 0);
    assert_int_equal((int)std::cout.rdstate(), (int)std::ios::failbit);
    std::cout.clear();
    /* and a caller who enabled stream exceptions gets none from the guard */
    std::cout.exceptions(std::ios::badbit | std::ios::failbit);
    assert_int_equal(tlbf_sb_mass_matrix(m, s, M, &err), 0);
    std::cout.exceptions(std::ios::goodbit);
    assert_int_equal((int)std::cout.rdstate(), (int)std::ios::goodbit);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

static void test_callback_sees_real_stream(void **state)
{
    (void)state;
    Capture out(std::cout);
    tlbf_sb_state *s = nullptr;
    tlbf_sb_model *m = chain(&s);
    CallbackSeen seen{out.text.rdbuf()};
    tlbf_sb_integrator *it = nullptr;
    const tlbf_sb_integrator_options opt = {1e-6, 0, 0};
    tlbf_error err{};
    assert_int_equal(tlbf_sb_integrator_create(m, s, &opt, force_writing_to_cout, &seen, &it, &err),
                     0);
    assert_int_equal(tlbf_sb_integrator_step_to(it, 0.02, &err), 0);
    print_message("  %d callback evaluations, %d with the caller's std::cout\n", seen.calls,
                  seen.real_stream);
    assert_true(seen.calls > 0);
    assert_int_equal(seen.real_stream, seen.calls);
    /* every "x" the callback wrote arrived */
    assert_int_equal((int)out.text.str().size(), seen.calls);
    assert_true(std::cout.rdbuf() == out.text.rdbuf());
    tlbf_sb_integrator_free(it);
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

static void test_streams_restored_after_threads(void **state)
{
    (void)state;
    Capture out(std::cout);
    tlbf_sb_state *s = nullptr;
    tlbf_sb_model *m = chain(&s);
    int failures[2] = {0, 0};
    std::thread th[2];
    for (int t = 0; t < 2; ++t)
        th[t] = std::thread([m, t, &failures] {
            tlbf_sb_state *mine = nullptr;
            tlbf_error e{};
            if (tlbf_sb_state_create(m, &mine, &e) != 0) {
                ++failures[t];
                return;
            }
            double q[13] = {0}, M[13 * 13];
            for (int k = 0; k < 2000; ++k) {
                q[0] = 1e-3 * k;
                if (tlbf_sb_set_q(m, mine, q, &e) || tlbf_sb_mass_matrix(m, mine, M, &e))
                    ++failures[t];
            }
            tlbf_sb_state_free(mine);
        });
    for (std::thread &t : th)
        t.join();
    assert_int_equal(failures[0] + failures[1], 0);
    assert_true(std::cout.rdbuf() == out.text.rdbuf());
    std::cout << "still here";
    assert_string_equal(out.text.str().c_str(), "still here");
    tlbf_sb_state_free(s);
    tlbf_sb_model_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_streams_restored_after_calls),
        cmocka_unit_test(test_callback_sees_real_stream),
        cmocka_unit_test(test_streams_restored_after_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
