/* tlbf_test_arm3.h - the planar 3-link arm that test_posture and test_reach
 * share: links along x at q = 0, pins about z, gravity -y, point masses at
 * MC along each link. At each joint a flexor PathActuator runs straight from
 * HGT above the joint (on the proximal body) to BB along the distal link,
 * l+ = sqrt(BB^2 + HGT^2 - 2 HGT BB sin q), moment arm
 * r+ = HGT BB cos q / l+; an extensor from HGT below, l- = sqrt(BB^2 +
 * HGT^2 + 2 HGT BB sin q), as strong. Closed forms in the tests use these
 * numbers. */
#ifndef TLBF_TEST_ARM3_H
#define TLBF_TEST_ARM3_H

static const double ARM3_LEN[3] = {0.3, 0.25, 0.2}, ARM3_MASS[3] = {2.0, 1.5, 0.5};
static const double ARM3_MC[3] = {0.15, 0.12, 0.1}, ARM3_HGT[3] = {0.05, 0.04, 0.03};
static const double ARM3_BB[3] = {0.1, 0.08, 0.06}, ARM3_F0[3] = {3000, 2000, 1000};
static const double ARM3_G0 = 9.80665;

/* Write the arm as a tlbf-model-1 file with its first n_muscles muscles of
 * m1f m2f m3f m1e m2e m3e (3: flexors only, 6: flexor-extensor pairs);
 * muscle_fields ("" or JSON members with a leading comma) go into each. */
void tlbf_test_write_arm3(const char *path, int n_muscles, const char *muscle_fields);

#endif
