// Generator of the SD-WLS elimination template.
//
// Writes globalinit/src/sdwls_template.inc, the action-matrix template used by
// globalinit/src/sdwls_solver.cc. Usage:
//   rangepose_generate_template > globalinit/src/sdwls_template.inc
// A test (tests/tools/template_generator_test.cc) regenerates the file and
// checks that it equals the committed one.
//
// The problem (Trawny & Roumeliotis, ICRA 2010, eq. 13-14; PROBLEM.md): the
// SD-WLS cost is F = 1/2 [m;1]^T M [m;1]. In toric coordinates P = x + iy,
// Pb = x - iy, z = c + is the lifted vector is a linear image of the Laurent
// monomials n = [P Pb, P/z, Pb z, P, Pb, z, 1/z, 1], so F = 1/2 n^T H n with H
// complex symmetric. The stationarity conditions dF/dP = 0, dF/dPb = 0,
// z dF/dz = 0 (multiplied by powers of z to be polynomials) have 28 solutions
// (SOLVER_NOTES.md). We build a Macaulay-style matrix of the three equations
// times monomials, over the prime field GF(2^31 - 1) with a random symmetric
// H, and remove rows greedily while the 10 monomials z*B \ B ("reducible")
// can still be expressed in the quotient basis B. The result is the list of
// (equation, multiplier) rows, the column order and the action-matrix map.
// Everything is deterministic (fixed seed), so the output is reproducible.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace {

constexpr uint64_t kPrime = 2147483647ULL;  // 2^31 - 1

struct Monomial {
  int p = 0, pb = 0, z = 0;  // exponents of P, Pb, z
  bool operator<(const Monomial& o) const {
    return std::tie(p, pb, z) < std::tie(o.p, o.pb, o.z);
  }
  bool operator==(const Monomial& o) const {
    return p == o.p && pb == o.pb && z == o.z;
  }
  Monomial operator*(const Monomial& o) const {
    return Monomial{p + o.p, pb + o.pb, z + o.z};
  }
  int degree() const { return p + pb; }
};

std::string MonomialName(const Monomial& m) {
  std::string s;
  auto add = [&s](const char* var, int e) {
    if (e == 0) return;
    if (!s.empty()) s += " ";
    s += var;
    if (e != 1) s += "^" + std::to_string(e);
  };
  add("P", m.p);
  add("Pb", m.pb);
  add("z", m.z);
  return s.empty() ? "1" : s;
}

// Index of H(a, b), a <= b, in the 36 upper-triangular entries (row-major).
int SymIndex(int a, int b) {
  if (a > b) std::swap(a, b);
  return a * 8 - a * (a - 1) / 2 + (b - a);
}

// A coefficient: sum of factor * H[sym_index].
using Coefficient = std::map<int, int>;
// A polynomial with symbolic coefficients.
using SymbolicPolynomial = std::map<Monomial, Coefficient>;

// n = [P Pb, P/z, Pb z, P, Pb, z, 1/z, 1].
const std::array<Monomial, 8> kLifted = {{{1, 1, 0},
                                          {1, 0, -1},
                                          {0, 1, 1},
                                          {1, 0, 0},
                                          {0, 1, 0},
                                          {0, 0, 1},
                                          {0, 0, -1},
                                          {0, 0, 0}}};

// Derivative operators on the entries of n: D(n_a) = factor * monomial.
struct Term {
  int factor;
  Monomial monomial;
  int index;  // which entry of n
};

std::vector<Term> DerivativeTerms(int equation) {
  std::vector<Term> terms;
  for (int a = 0; a < 8; ++a) {
    const Monomial& n = kLifted[a];
    int factor = 0;
    Monomial d = n;
    if (equation == 0 && n.p > 0) {  // d/dP
      factor = n.p;
      d.p -= 1;
    } else if (equation == 1 && n.pb > 0) {  // d/dPb
      factor = n.pb;
      d.pb -= 1;
    } else if (equation == 2 && n.z != 0) {  // z d/dz
      factor = n.z;
    }
    if (factor != 0) terms.push_back({factor, d, a});
  }
  return terms;
}

// Equation k: sum_a D(n_a) (H n)_a, shifted to non-negative z exponents.
SymbolicPolynomial BuildEquation(int equation) {
  SymbolicPolynomial poly;
  for (const Term& t : DerivativeTerms(equation)) {
    for (int b = 0; b < 8; ++b) {
      Coefficient& c = poly[t.monomial * kLifted[b]];
      c[SymIndex(t.index, b)] += t.factor;
    }
  }
  // Drop cancelled terms.
  for (auto it = poly.begin(); it != poly.end();) {
    for (auto jt = it->second.begin(); jt != it->second.end();) {
      jt = jt->second == 0 ? it->second.erase(jt) : std::next(jt);
    }
    it = it->second.empty() ? poly.erase(it) : std::next(it);
  }
  int min_z = 0;
  for (const auto& [m, c] : poly) min_z = std::min(min_z, m.z);
  SymbolicPolynomial shifted;
  for (const auto& [m, c] : poly) shifted[Monomial{m.p, m.pb, m.z - min_z}] = c;
  return shifted;
}

uint64_t MulMod(uint64_t a, uint64_t b) { return (a * b) % kPrime; }
uint64_t PowMod(uint64_t a, uint64_t e) {
  uint64_t r = 1;
  while (e) {
    if (e & 1) r = MulMod(r, a);
    a = MulMod(a, a);
    e >>= 1;
  }
  return r;
}
uint64_t InvMod(uint64_t a) { return PowMod(a, kPrime - 2); }
uint64_t ToField(int64_t v) {
  int64_t r = v % static_cast<int64_t>(kPrime);
  return static_cast<uint64_t>(r < 0 ? r + static_cast<int64_t>(kPrime) : r);
}

// The quotient basis (SOLVER_NOTES.md), exponents of (P, Pb, z).
const std::vector<Monomial> kBasis = {
    {0, 0, 4}, {0, 1, 3}, {1, 0, 3}, {0, 0, 3}, {0, 2, 2}, {1, 1, 2},
    {0, 1, 2}, {2, 0, 2}, {1, 0, 2}, {0, 0, 2}, {0, 3, 1}, {1, 2, 1},
    {0, 2, 1}, {1, 1, 1}, {0, 1, 1}, {2, 0, 1}, {1, 0, 1}, {0, 0, 1},
    {0, 3, 0}, {1, 2, 0}, {0, 2, 0}, {2, 1, 0}, {1, 1, 0}, {0, 1, 0},
    {3, 0, 0}, {2, 0, 0}, {1, 0, 0}, {0, 0, 0}};

using NumericPolynomial = std::vector<std::pair<Monomial, uint64_t>>;

// The equations over GF(p) for the upper triangle `h` of H.
std::array<NumericPolynomial, 3> Evaluate(
    const std::array<SymbolicPolynomial, 3>& equations,
    const std::array<uint64_t, 36>& h) {
  std::array<NumericPolynomial, 3> numeric;
  for (int k = 0; k < 3; ++k) {
    for (const auto& [m, coeff] : equations[k]) {
      uint64_t value = 0;
      for (const auto& [idx, factor] : coeff) {
        value = (value + MulMod(h[idx], ToField(factor))) % kPrime;
      }
      numeric[k].push_back({m, value});
    }
  }
  return numeric;
}

struct Row {
  int equation;
  Monomial multiplier;
};

class TemplateSearch {
 public:
  TemplateSearch(const std::array<SymbolicPolynomial, 3>& equations,
                 const std::array<NumericPolynomial, 3>&
                     numeric)
      : equations_(equations), numeric_(numeric) {
    for (const Monomial& b : kBasis) basis_set_.insert(b);
    for (const Monomial& b : kBasis) {
      const Monomial zb = b * Monomial{0, 0, 1};
      if (!basis_set_.count(zb)) reducible_.push_back(zb);
    }
  }

  const std::vector<Monomial>& reducible() const { return reducible_; }

  // Columns of the rows: excess monomials (neither basis nor reducible),
  // sorted by decreasing degree, then reducible, then basis.
  std::vector<Monomial> ExcessColumns(const std::vector<Row>& rows) const {
    std::set<Monomial> all;
    for (const Row& r : rows) {
      for (const auto& [m, c] : numeric_[r.equation]) all.insert(m * r.multiplier);
    }
    std::set<Monomial> reducible(reducible_.begin(), reducible_.end());
    std::vector<Monomial> excess;
    for (const Monomial& m : all) {
      if (!basis_set_.count(m) && !reducible.count(m)) excess.push_back(m);
    }
    std::sort(excess.begin(), excess.end(),
              [](const Monomial& a, const Monomial& b) {
                if (a.degree() + a.z != b.degree() + b.z)
                  return a.degree() + a.z > b.degree() + b.z;
                return b < a;
              });
    return excess;
  }

  // Gaussian elimination over GF(p) on the excess + reducible columns.
  // Returns whether every reducible column is a pivot; fills the excess
  // pivot columns when asked.
  bool Feasible(const std::vector<Row>& rows,
                std::vector<Monomial>* excess_pivots = nullptr) const {
    const std::vector<Monomial> excess = ExcessColumns(rows);
    std::map<Monomial, int> column;
    for (const Monomial& m : excess) column.emplace(m, column.size());
    for (const Monomial& m : reducible_) column.emplace(m, column.size());
    const int num_cols = static_cast<int>(column.size());
    const int num_rows = static_cast<int>(rows.size());
    std::vector<uint64_t> a(static_cast<size_t>(num_rows) * num_cols, 0);
    for (int i = 0; i < num_rows; ++i) {
      for (const auto& [m, c] : numeric_[rows[i].equation]) {
        auto it = column.find(m * rows[i].multiplier);
        if (it != column.end()) a[i * num_cols + it->second] = c;
      }
    }
    int rank = 0, reducible_pivots = 0;
    const int num_excess = static_cast<int>(excess.size());
    for (int col = 0; col < num_cols && rank < num_rows; ++col) {
      int pivot = -1;
      for (int i = rank; i < num_rows; ++i) {
        if (a[i * num_cols + col] != 0) {
          pivot = i;
          break;
        }
      }
      if (pivot < 0) {
        if (col >= num_excess) return false;  // reducible column not reached
        continue;
      }
      if (col >= num_excess) ++reducible_pivots;
      if (col < num_excess && excess_pivots) excess_pivots->push_back(excess[col]);
      if (pivot != rank) {
        for (int j = col; j < num_cols; ++j) {
          std::swap(a[pivot * num_cols + j], a[rank * num_cols + j]);
        }
      }
      const uint64_t inv = InvMod(a[rank * num_cols + col]);
      for (int i = rank + 1; i < num_rows; ++i) {
        const uint64_t f = MulMod(a[i * num_cols + col], inv);
        if (f == 0) continue;
        for (int j = col; j < num_cols; ++j) {
          const uint64_t s = MulMod(f, a[rank * num_cols + j]);
          uint64_t& t = a[i * num_cols + j];
          t = t >= s ? t - s : t + kPrime - s;
        }
      }
      ++rank;
    }
    // Every reducible column must have received a pivot.
    return reducible_pivots == static_cast<int>(reducible_.size());
  }

 private:
  const std::array<SymbolicPolynomial, 3>& equations_;
  const std::array<NumericPolynomial, 3>& numeric_;
  std::set<Monomial> basis_set_;
  std::vector<Monomial> reducible_;
};

}  // namespace

constexpr int kShuffles = 10;
constexpr int kMinZ = -3;

int main() {
  std::array<SymbolicPolynomial, 3> equations;
  for (int k = 0; k < 3; ++k) equations[k] = BuildEquation(k);

  // A generic symmetric H over GF(p), fixed seed.
  std::mt19937_64 rng(20100503);
  std::uniform_int_distribution<uint64_t> dist(1, kPrime - 1);
  std::array<uint64_t, 36> h;
  for (uint64_t& v : h) v = dist(rng);
  const auto numeric = Evaluate(equations, h);

  TemplateSearch search(equations, numeric);
  for (int k = 0; k < 3; ++k) {
    std::fprintf(stderr, "equation %d:", k);
    for (const auto& [m, c] : numeric[k]) std::fprintf(stderr, " %s,", MonomialName(m).c_str());
    std::fprintf(stderr, "\n");
  }

  // Expand: every multiple of an equation by P^a Pb^b z^c whose monomials
  // all lie in the box {a + b <= max_degree, kMinZ <= c <= max_z}; take the
  // feasible box with the fewest rows. z is invertible on the solutions (none
  // has z = 0), so negative powers of z are allowed: they make the template
  // much smaller.
  std::vector<Row> rows;
  for (int max_degree = 3; max_degree <= 8; ++max_degree) {
    for (int max_z = 4; max_z <= 8; ++max_z) {
      std::vector<Row> box;
      for (int k = 0; k < 3; ++k) {
        for (int a = 0; a <= max_degree; ++a) {
          for (int b = 0; a + b <= max_degree; ++b) {
            for (int c = kMinZ - 4; c <= max_z; ++c) {
              bool inside = true;
              for (const auto& [m, coeff] : numeric[k]) {
                const Monomial t = m * Monomial{a, b, c};
                inside = inside && t.degree() <= max_degree && t.z <= max_z &&
                         t.z >= kMinZ;
              }
              if (inside) box.push_back({k, Monomial{a, b, c}});
            }
          }
        }
      }
      const bool feasible = search.Feasible(box);
      std::fprintf(stderr, "box degree %d, z %d: %zu rows, %s\n", max_degree,
                   max_z, box.size(), feasible ? "feasible" : "not feasible");
      if (feasible && (rows.empty() || box.size() < rows.size())) rows = box;
    }
  }
  if (rows.empty()) {
    std::fprintf(stderr, "no feasible template found\n");
    return 1;
  }
  // Greedy row removal. The result depends on the order in which rows are
  // tried; try the degree order and a number of seeded shuffles (own
  // Fisher-Yates, so the output is the same on every platform) and keep the
  // smallest template.
  auto greedy = [&search](const std::vector<Row>& order) {
    std::vector<Row> kept = order;
    for (size_t i = 0; i < order.size(); ++i) {
      std::vector<Row> trial;
      for (const Row& r : kept) {
        if (!(r.equation == order[i].equation &&
              r.multiplier == order[i].multiplier)) {
          trial.push_back(r);
        }
      }
      if (search.Feasible(trial)) kept = trial;
    }
    return kept;
  };
  std::vector<Row> order = rows;
  std::stable_sort(order.begin(), order.end(), [](const Row& a, const Row& b) {
    return a.multiplier.degree() + a.multiplier.z >
           b.multiplier.degree() + b.multiplier.z;
  });
  // First remove whole columns: drop every row that contains an excess
  // monomial, highest degree first, while feasible.
  auto column_greedy = [&search, &numeric](std::vector<Row> kept, int key) {
    std::vector<Monomial> excess = search.ExcessColumns(kept);
    auto weight = [key](const Monomial& m) {
      switch (key) {
        case 0: return m.degree() + m.z;
        case 1: return 10 * m.degree() + m.z;
        case 2: return 10 * m.z + m.degree();
        case 3: return 10 * std::max(m.p, m.pb) + m.z;
        default: return 2 * m.degree() + m.z;
      }
    };
    std::stable_sort(excess.begin(), excess.end(),
                     [&](const Monomial& a, const Monomial& b) {
                       return weight(a) > weight(b);
                     });
    for (const Monomial& e : excess) {
      std::vector<Row> trial;
      for (const Row& r : kept) {
        bool contains = false;
        for (const auto& [m, c] : numeric[r.equation]) {
          contains = contains || m * r.multiplier == e;
        }
        if (!contains) trial.push_back(r);
      }
      if (trial.size() < kept.size() && search.Feasible(trial)) kept = trial;
    }
    return kept;
  };
  std::vector<Row> kept = order;
  for (int key = 0; key < 5; ++key) {
    std::vector<Row> reduced = greedy(column_greedy(order, key));
    std::fprintf(stderr, "column key %d: %zu rows\n", key, reduced.size());
    if (reduced.size() < kept.size()) kept = reduced;
  }
  order = kept;
  std::mt19937_64 shuffle_rng(1);
  for (int trial = 0; trial < kShuffles; ++trial) {
    for (size_t i = order.size() - 1; i > 0; --i) {
      std::swap(order[i], order[shuffle_rng() % (i + 1)]);
    }
    std::vector<Row> candidate = greedy(order);
    std::fprintf(stderr, "shuffle %d: %zu rows\n", trial, candidate.size());
    if (candidate.size() < kept.size()) kept = candidate;
  }
  std::sort(kept.begin(), kept.end(), [](const Row& a, const Row& b) {
    return std::tie(a.equation, a.multiplier) <
           std::tie(b.equation, b.multiplier);
  });
  std::vector<Monomial> excess_pivots;
  search.Feasible(kept, &excess_pivots);
  const std::vector<Monomial> all_excess = search.ExcessColumns(kept);
  std::fprintf(stderr,
               "template: %zu rows, %zu excess (%zu before pruning), %zu "
               "reducible, %zu basis\n",
               kept.size(), excess_pivots.size(), all_excess.size(),
               search.reducible().size(), kBasis.size());
  // Excess columns that are not pivots are combinations of the pivot ones
  // (checked on a second instance below), so they can be dropped.
  if (kept.size() != excess_pivots.size() + search.reducible().size()) {
    std::fprintf(stderr, "template is not square with full-rank excess block\n");
    return 1;
  }
  // Check genericity on a second random instance.
  {
    std::array<uint64_t, 36> h2;
    for (uint64_t& v : h2) v = dist(rng);
    const auto numeric2 = Evaluate(equations, h2);
    TemplateSearch check(equations, numeric2);
    std::vector<Monomial> pivots2;
    if (!check.Feasible(kept, &pivots2) || pivots2 != excess_pivots) {
      std::fprintf(stderr, "template fails on a second random instance\n");
      return 1;
    }
  }

  // Columns: excess, reducible, basis.
  std::vector<Monomial> columns = excess_pivots;
  for (const Monomial& m : search.reducible()) columns.push_back(m);
  for (const Monomial& m : kBasis) columns.push_back(m);
  std::map<Monomial, int> column_index;
  for (size_t i = 0; i < columns.size(); ++i) column_index[columns[i]] = i;

  std::printf(
      "// AUTOGENERATED by tools/generate_sdwls_template.cc. DO NOT EDIT.\n"
      "// Regenerate: rangepose_generate_template > "
      "globalinit/src/sdwls_template.inc\n"
      "// (tests/tools/template_generator_test.cc checks this file is up to "
      "date).\n"
      "//\n"
      "// Elimination template for the SD-WLS stationarity conditions in toric\n"
      "// coordinates (P, Pb, z), action matrix of multiplication by z.\n"
      "// Unknowns n = [P Pb, P/z, Pb z, P, Pb, z, 1/z, 1], F = 1/2 n^T H n.\n"
      "// Equations: z^a dF/dP, z^b dF/dPb, z^c (z dF/dz), shifted to\n"
      "// non-negative powers of z.\n"
      "// Template: %zu rows x %zu columns (%zu excess, %zu reducible, %zu "
      "basis).\n\n",
      kept.size(), columns.size(), excess_pivots.size(),
      search.reducible().size(), kBasis.size());
  std::printf("namespace rangepose {\nnamespace internal {\nnamespace sdwls_template {\n\n");
  std::printf("constexpr int kNumRows = %zu;\n", kept.size());
  std::printf("constexpr int kNumExcess = %zu;\n", excess_pivots.size());
  std::printf("constexpr int kNumReducible = %zu;\n", search.reducible().size());
  std::printf("constexpr int kNumBasis = %zu;\n", kBasis.size());
  std::printf("constexpr int kNumColumns = %zu;\n\n", columns.size());

  // Coefficients of the equations as linear forms in H.
  std::printf(
      "// Coefficient `coefficient` of equation `equation` is the sum over its\n"
      "// terms of factor * H(h_row, h_col), H symmetric.\n");
  std::printf("struct CoefficientTerm {\n  int equation, coefficient, h_row, h_col, factor;\n};\n");
  int num_coefficients[3];
  std::printf("constexpr CoefficientTerm kCoefficientTerms[] = {\n");
  size_t num_terms = 0;
  for (int k = 0; k < 3; ++k) {
    int j = 0;
    for (const auto& [m, coeff] : equations[k]) {
      for (const auto& [idx, factor] : coeff) {
        int a = 0;
        while (a < 7 && SymIndex(a, a) + (7 - a) < idx) ++a;
        const int b = a + (idx - SymIndex(a, a));
        std::printf("    {%d, %d, %d, %d, %d},  // %s\n", k, j, a, b, factor,
                    MonomialName(m).c_str());
        ++num_terms;
      }
      ++j;
    }
    num_coefficients[k] = j;
  }
  std::printf("};\nconstexpr int kNumCoefficientTerms = %zu;\n", num_terms);
  std::printf("constexpr int kNumCoefficients[3] = {%d, %d, %d};\n\n",
              num_coefficients[0], num_coefficients[1], num_coefficients[2]);

  // Template entries.
  std::printf("// Template entry (row, column) = coefficient `coefficient` of `equation`.\n");
  std::printf("struct TemplateEntry {\n  int row, column, equation, coefficient;\n};\n");
  std::printf("constexpr TemplateEntry kTemplateEntries[] = {\n");
  size_t num_entries = 0;
  for (size_t i = 0; i < kept.size(); ++i) {
    int j = 0;
    std::printf("    // row %zu: %s * equation %d\n", i,
                MonomialName(kept[i].multiplier).c_str(), kept[i].equation);
    for (const auto& [m, coeff] : equations[kept[i].equation]) {
      const Monomial t = m * kept[i].multiplier;
      auto it = column_index.find(t);
      if (it == column_index.end() &&
          std::find(all_excess.begin(), all_excess.end(), t) !=
              all_excess.end()) {
        ++j;  // a dropped (dependent) excess column
        continue;
      }
      if (it == column_index.end()) {
        std::fprintf(stderr, "internal error: monomial without column\n");
        return 1;
      }
      std::printf("    {%zu, %d, %d, %d},\n", i, it->second, kept[i].equation, j);
      ++num_entries;
      ++j;
    }
  }
  std::printf("};\nconstexpr int kNumTemplateEntries = %zu;\n\n", num_entries);

  std::printf("// Basis monomials (exponents of P, Pb, z), columns kNumExcess + kNumReducible + j.\n");
  std::printf("constexpr int kBasisExponents[kNumBasis][3] = {\n");
  for (const Monomial& b : kBasis) std::printf("    {%d, %d, %d},\n", b.p, b.pb, b.z);
  std::printf("};\n\n");
  std::printf("// Column of z * (basis monomial j): reducible if < kNumExcess + kNumReducible.\n");
  std::printf("constexpr int kActionColumn[kNumBasis] = {\n   ");
  for (const Monomial& b : kBasis) std::printf(" %d,", column_index.at(b * Monomial{0, 0, 1}));
  std::printf("\n};\n\n");
  auto basis_index = [](const Monomial& m) {
    return static_cast<int>(std::find(kBasis.begin(), kBasis.end(), m) - kBasis.begin());
  };
  std::printf("constexpr int kBasisIndexOne = %d;\n", basis_index({0, 0, 0}));
  std::printf("constexpr int kBasisIndexP = %d;\n", basis_index({1, 0, 0}));
  std::printf("constexpr int kBasisIndexPb = %d;\n", basis_index({0, 1, 0}));
  std::printf("constexpr int kBasisIndexZ = %d;\n\n", basis_index({0, 0, 1}));
  std::printf("}  // namespace sdwls_template\n}  // namespace internal\n}  // namespace rangepose\n");
  return 0;
}
