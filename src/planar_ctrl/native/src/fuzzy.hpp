// The hot path of planar_ctrl.fuzzy.FuzzySystem.evaluate for two inputs.
//
// The tables are not rebuilt here: the Python engine compiles a system into
// cells (one per pair of input segments) holding the rules that can fire there
// and the closed-form centroid coefficients of the output terms they reach;
// those tables are exported as flat arrays and this code runs the same
// arithmetic in the same order, so both paths return the same bits.
#pragma once

#include <algorithm>
#include <vector>

namespace planar_native {

struct FuzzyTables {
  double lo0 = 0, hi0 = 0, lo1 = 0, hi1 = 0, c0 = 0;
  std::vector<double> bp0, bp1;  // segment breakpoints of each input
  int nseg1 = 0;                 // segments of input 1 (cells are row-major)
  // Per cell c: fire entries [fire_off[c], fire_off[c+1]) of (o_e, w_e, o_de, w_de),
  // output slot fire_slot; centroid coefficients geom (A1, A2, M1, M2, M3) per slot
  // [geom_off[c], ...); neighbour overlaps (w, m0) between slots pair_i, pair_j.
  std::vector<int> fire_off, fire_slot, geom_off, pair_off, pair_i, pair_j;
  std::vector<double> fire, geom, pair_w, pair_m0;

  double evaluate(double x, double y) const {
    // Inputs outside the universes are clipped, as FuzzySystem._clean does.
    x = x < lo0 ? lo0 : (x > hi0 ? hi0 : x);
    y = y < lo1 ? lo1 : (y > hi1 ? hi1 : y);
    const int i = static_cast<int>(std::upper_bound(bp0.begin(), bp0.end(), x) - bp0.begin());
    const int j = static_cast<int>(std::upper_bound(bp1.begin(), bp1.end(), y) - bp1.begin());
    const int c = i * nseg1 + j;
    const int g0 = geom_off[c], ncand = geom_off[c + 1] - g0;
    double al[16] = {0.0};  // strengths per reachable output term (<= the output's terms)
    for (int f = fire_off[c]; f < fire_off[c + 1]; ++f) {
      const double* e = &fire[4 * f];
      double mi = e[1] == 0.0 ? 1.0 : (x - e[0]) / e[1];
      const double mj = e[3] == 0.0 ? 1.0 : (y - e[2]) / e[3];
      if (mj < mi) mi = mj;
      const int k = fire_slot[f];
      if (mi > al[k]) al[k] = mi;
    }
    double area = 0.0, mom = 0.0;
    for (int k = 0; k < ncand; ++k) {
      const double a = al[k];
      if (a > 0.0) {
        const double* gk = &geom[5 * (g0 + k)];
        area += a * (gk[0] + a * gk[1]);
        mom += a * (gk[2] + a * (gk[3] + a * gk[4]));
      }
    }
    for (int p = pair_off[c]; p < pair_off[c + 1]; ++p) {
      const double ai = al[pair_i[p]], aj = al[pair_j[p]];
      const double a = ai < aj ? ai : aj;
      if (a > 0.0) {
        const double w = pair_w[p];
        const double ov = a <= 0.5 ? w * (a - a * a) : 0.25 * w;
        area -= ov;
        mom -= ov * pair_m0[p];
      }
    }
    return area > 0.0 ? c0 + mom / area : c0;
  }
};

}  // namespace planar_native
