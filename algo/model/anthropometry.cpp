// de Leva (1996) Table 4 arm rows: the numbers behind armInertiaFromAnthropometry().
#include <armcap/algo/anthropometry.h>

namespace armcap::algo {

namespace {

// P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
// J. Biomechanics 29(9):1223-1230, 1996, Table 4 ("Adjusted Zatsiorsky-Seluyanov's segment
// inertia parameters"), percentages converted to fractions. Columns, in order:
//   mass (% of body mass), CM position (% of segment length from the proximal endpoint),
//   radius of gyration about the sagittal, transverse, longitudinal axes (% of length),
//   mean segment length of the reference subjects (Table 1/4, mm -> m).
// Segment endpoints: upper arm SJC-EJC (shoulder and elbow joint centres), forearm
// EJC-WJC (elbow and wrist joint centres), hand WJC-MET3 (third metacarpale).
// Reference subjects: males 1.741 m / 73.0 kg, females 1.735 m / 61.9 kg.
constexpr ArmSegmentTable kDeLevaMale{
    // mass    CM      r_sag  r_trans r_long  length
    {0.0271, 0.5772, 0.285, 0.269, 0.158, 0.2817},  // upper arm
    {0.0162, 0.4574, 0.276, 0.265, 0.121, 0.2689},  // forearm
    {0.0061, 0.7900, 0.628, 0.513, 0.401, 0.0862},  // hand
    1.741,
};

constexpr ArmSegmentTable kDeLevaFemale{
    // mass    CM      r_sag  r_trans r_long  length
    {0.0255, 0.5754, 0.278, 0.260, 0.148, 0.2751},  // upper arm
    {0.0138, 0.4559, 0.261, 0.257, 0.094, 0.2643},  // forearm
    {0.0056, 0.7474, 0.531, 0.454, 0.335, 0.0780},  // hand
    1.735,
};

}  // namespace

const ArmSegmentTable& deLeva1996(Sex sex) {
  return sex == Sex::Female ? kDeLevaFemale : kDeLevaMale;
}

}  // namespace armcap::algo
