// Generator of the SD-WLS elimination template (real arithmetic).
//
// Writes globalinit/src/sdwls_template.inc, the action-matrix template used by
// globalinit/src/sdwls_solver.cc:
//   rangepose_generate_template > globalinit/src/sdwls_template.inc
// tests/tools/template_generator_test.cc regenerates it and checks that it
// equals the committed file. Deterministic: fixed seeds.
//
// The system (Trawny & Roumeliotis, ICRA 2010, eq. 13-14; docs/math.md,
// "Data matrix", and docs/sdwls_template.md, "Toric coordinates", "Real
// structure" and "Generator"): the SD-WLS cost is F = 1/2 [m;1]^T M [m;1].
// In toric coordinates P = x + iy, Pb = x - iy, z = c + is the lifted vector
// is a linear image of the Laurent monomials
// n = [P Pb, P/z, Pb z, P, Pb, z, 1/z, 1], so F = 1/2 n^T H n with
// H = T^T M T complex symmetric. The stationarity conditions f0 = dF/dP,
// f1 = dF/dPb, f2 = z dF/dz have 28 solutions, none with z = 0, so we work
// with Laurent polynomials (any power of z may multiply an equation).
//
// Real structure. For real M the map sigma(P^a Pb^b z^c) = P^b Pb^a z^-c with
// complex conjugation of the coefficients fixes F, swaps f0 and f1 and sends
// f2 to -f2. For a sigma-closed set of monomials, the functions
//   r_m = m + sigma(m),  s_m = i (m - sigma(m))   (m != sigma(m)),  m itself
//   (m = sigma(m))
// are real at the real solutions, and sigma-invariant ideal elements have real
// coordinates in them. So with a sigma-closed quotient basis B, sigma-closed
// rows and the sigma-invariant action function c = (z + 1/z) / 2 = cos(theta),
// the whole template and the 28 x 28 action matrix are real.
//
// Search: over GF(2^31 - 1) with a random symmetric H, take every multiple of
// an equation whose monomials lie in a sigma-symmetric box; drop sigma-orbits
// of rows greedily while every reducible monomial (c B \ B) can still be
// eliminated down to B.
#include <algorithm>
#include <array>
#include <complex>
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
  int p = 0, pb = 0, z = 0;  // exponents of P, Pb, z (z may be negative)
  bool operator<(const Monomial& o) const {
    return std::tie(p, pb, z) < std::tie(o.p, o.pb, o.z);
  }
  bool operator==(const Monomial& o) const {
    return p == o.p && pb == o.pb && z == o.z;
  }
  bool operator!=(const Monomial& o) const { return !(*this == o); }
  Monomial operator*(const Monomial& o) const {
    return Monomial{p + o.p, pb + o.pb, z + o.z};
  }
  int degree() const { return p + pb; }
};

Monomial Sigma(const Monomial& m) { return Monomial{m.pb, m.p, -m.z}; }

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

// Index of H(a, b), a <= b, among the 36 upper-triangular entries.
int SymIndex(int a, int b) {
  if (a > b) std::swap(a, b);
  return a * 8 - a * (a - 1) / 2 + (b - a);
}
std::pair<int, int> SymEntry(int index) {
  for (int a = 0; a < 8; ++a) {
    for (int b = a; b < 8; ++b) {
      if (SymIndex(a, b) == index) return {a, b};
    }
  }
  return {-1, -1};
}

using Coefficient = std::map<int, int>;  // H index -> integer factor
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
// sigma on the entries of n (conj(T) = T Pi): 1 <-> 2, 3 <-> 4, 5 <-> 6.
const std::array<int, 8> kLiftedSigma = {0, 2, 1, 4, 3, 6, 5, 7};

// Equation k: sum_a D_k(n_a) (H n)_a with D_0 = d/dP, D_1 = d/dPb,
// D_2 = z d/dz. Laurent, not shifted.
SymbolicPolynomial BuildEquation(int equation) {
  SymbolicPolynomial poly;
  for (int a = 0; a < 8; ++a) {
    const Monomial& n = kLifted[a];
    int factor = 0;
    Monomial d = n;
    if (equation == 0 && n.p > 0) {
      factor = n.p;
      d.p -= 1;
    } else if (equation == 1 && n.pb > 0) {
      factor = n.pb;
      d.pb -= 1;
    } else if (equation == 2 && n.z != 0) {
      factor = n.z;
    }
    if (factor == 0) continue;
    for (int b = 0; b < 8; ++b) {
      poly[d * kLifted[b]][SymIndex(a, b)] += factor;
    }
  }
  for (auto it = poly.begin(); it != poly.end();) {
    for (auto jt = it->second.begin(); jt != it->second.end();) {
      jt = jt->second == 0 ? it->second.erase(jt) : std::next(jt);
    }
    it = it->second.empty() ? poly.erase(it) : std::next(it);
  }
  return poly;
}

// sigma(f_k) = kSigmaSign[k] f_kSigmaEquation[k].
constexpr int kSigmaEquation[3] = {1, 0, 2};
constexpr int kSigmaSign[3] = {1, 1, -1};

// Checks sigma(f_k) = sign f_k' symbolically: the coefficient of sigma(m) in
// f_k' equals sign * (coefficient of m in f_k) with conj(H) = Pi H Pi.
bool CheckSigmaSymmetry(const std::array<SymbolicPolynomial, 3>& equations) {
  for (int k = 0; k < 3; ++k) {
    const SymbolicPolynomial& f = equations[k];
    const SymbolicPolynomial& g = equations[kSigmaEquation[k]];
    if (f.size() != g.size()) return false;
    for (const auto& [m, coeff] : f) {
      auto it = g.find(Sigma(m));
      if (it == g.end()) return false;
      Coefficient mapped;
      for (const auto& [idx, factor] : coeff) {
        const auto [a, b] = SymEntry(idx);
        mapped[SymIndex(kLiftedSigma[a], kLiftedSigma[b])] +=
            kSigmaSign[k] * factor;
      }
      if (mapped != it->second) return false;
    }
  }
  return true;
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

// The sigma-closed quotient basis: at z^0 all P^a Pb^b with a + b <= 3; at
// z^1 eight of those ten times z (kLevel1Excluded names the two left out;
// `--search-basis` tries every choice); at z^-1 their images under sigma;
// and z^2, z^-2.
const std::array<Monomial, 2> kLevel1Excluded = {{{0, 1, 1}, {1, 0, 1}}};

std::vector<Monomial> QuotientBasis(const std::array<Monomial, 2>& excluded) {
  std::vector<Monomial> basis;
  for (int a = 0; a <= 3; ++a) {
    for (int b = 0; a + b <= 3; ++b) basis.push_back({a, b, 0});
  }
  for (int a = 0; a <= 3; ++a) {
    for (int b = 0; a + b <= 3; ++b) {
      const Monomial m{a, b, 1};
      if (m == excluded[0] || m == excluded[1]) continue;
      basis.push_back(m);
      basis.push_back(Sigma(m));
    }
  }
  basis.push_back({0, 0, 2});
  basis.push_back({0, 0, -2});
  return basis;
}

// --- Coefficients as real linear forms in M --------------------------------

using Complex = std::complex<double>;
using RealForm = std::map<int, double>;  // M upper-triangle index -> factor

// [m;1] = T n (docs/sdwls_template.md, "Toric coordinates"):
// q1 + i q2 = P/z, q1 - i q2 = Pb z, x + iy = P, c + is = z.
Complex ToricT(int row, int col) {
  const Complex half(0.5, 0.0), ihalf(0.0, 0.5);
  if (row == 0 && col == 0) return 1.0;
  if (row == 7 && col == 7) return 1.0;
  for (int pair = 0; pair < 3; ++pair) {
    const int r = 1 + 2 * pair, c = 1 + 2 * pair;
    if (row == r && (col == c || col == c + 1)) return half;
    if (row == r + 1 && col == c) return -ihalf;
    if (row == r + 1 && col == c + 1) return ihalf;
  }
  return 0.0;
}

// Re and Im of each coefficient c_{k,j} of f_k as linear forms in M, through
// H = T^T M T.
struct CoefficientForms {
  std::array<std::vector<RealForm>, 3> re, im;
};
CoefficientForms BuildCoefficientForms(
    const std::array<SymbolicPolynomial, 3>& equations) {
  std::array<std::map<int, Complex>, 36> h_forms;
  for (int a = 0; a < 8; ++a) {
    for (int b = a; b < 8; ++b) {
      for (int i = 0; i < 8; ++i) {
        for (int j = 0; j < 8; ++j) {
          const Complex t = ToricT(i, a) * ToricT(j, b);
          if (t != 0.0) h_forms[SymIndex(a, b)][SymIndex(i, j)] += t;
        }
      }
    }
  }
  CoefficientForms forms;
  for (int k = 0; k < 3; ++k) {
    for (const auto& [m, coeff] : equations[k]) {
      std::map<int, Complex> form;
      for (const auto& [idx, factor] : coeff) {
        for (const auto& [mi, v] : h_forms[idx]) {
          form[mi] += static_cast<double>(factor) * v;
        }
      }
      RealForm re, im;
      for (const auto& [mi, v] : form) {
        if (v.real() != 0.0) re[mi] = v.real();
        if (v.imag() != 0.0) im[mi] = v.imag();
      }
      forms.re[k].push_back(re);
      forms.im[k].push_back(im);
    }
  }
  return forms;
}

// A dyadic rational (all factors here are) in GF(p).
uint64_t DyadicToField(double value) {
  const double scaled = value * 1024.0;
  return MulMod(ToField(static_cast<int64_t>(std::llround(scaled))),
                InvMod(1024));
}

// Numeric Re/Im coefficients over GF(p) for a random real symmetric M.
struct NumericCoefficients {
  std::array<std::vector<std::array<uint64_t, 2>>, 3> value;  // [k][j][part]
};
NumericCoefficients EvaluateForms(const CoefficientForms& forms,
                                  const std::array<uint64_t, 36>& m) {
  NumericCoefficients out;
  for (int k = 0; k < 3; ++k) {
    for (size_t j = 0; j < forms.re[k].size(); ++j) {
      std::array<uint64_t, 2> v = {0, 0};
      for (int part = 0; part < 2; ++part) {
        const RealForm& f = part == 0 ? forms.re[k][j] : forms.im[k][j];
        for (const auto& [mi, factor] : f) {
          v[part] = (v[part] + MulMod(m[mi], DyadicToField(factor))) % kPrime;
        }
      }
      out.value[k].push_back(v);
    }
  }
  return out;
}

// --- Real rows ---------------------------------------------------------------

struct Row {
  int equation;
  Monomial multiplier;
  bool operator==(const Row& o) const {
    return equation == o.equation && multiplier == o.multiplier;
  }
  bool operator<(const Row& o) const {
    return std::tie(equation, multiplier) < std::tie(o.equation, o.multiplier);
  }
};
Row SigmaRow(const Row& r) {
  return Row{kSigmaEquation[r.equation], Sigma(r.multiplier)};
}

// A real column: r_m (part 0; m itself when fixed) or s_m (part 1) for the
// orbit representative m = min(m, sigma m).
using ColumnKey = std::pair<Monomial, int>;
Monomial Representative(const Monomial& m) { return std::min(m, Sigma(m)); }

struct Contribution {
  int equation, coefficient, part;  // part 0: Re c, 1: Im c
  double factor;
};
struct RealEntry {
  ColumnKey column;
  std::vector<Contribution> terms;
};

// A real row of the template: from a sigma-orbit {g, sigma g}, g = mu f_k,
// h1 = (g + sigma g) / 2 (which = 0) or h2 = (g - sigma g) / (2i) (which = 1);
// for a fixed orbit (sigma g = -g) h = i g. Its entries are Re h_m / Im h_m
// in the real columns.
struct RealRow {
  Row g;
  int which;  // 0: h1, 1: h2, 2: i g
  std::vector<RealEntry> entries;
  int weight() const {
    return g.multiplier.degree() + std::abs(g.multiplier.z);
  }
  bool operator<(const RealRow& o) const {
    return std::tie(g, which) < std::tie(o.g, o.which);
  }
  bool operator==(const RealRow& o) const {
    return g == o.g && which == o.which;
  }
};

class EquationIndex {
 public:
  explicit EquationIndex(const std::array<SymbolicPolynomial, 3>& equations)
      : equations_(equations) {
    for (int k = 0; k < 3; ++k) {
      int j = 0;
      for (const auto& [m, c] : equations[k]) index_[k][m] = j++;
    }
  }
  // Index of the coefficient of m / mu in f_k, or -1.
  int Find(int k, const Monomial& m, const Monomial& mu) const {
    const Monomial q{m.p - mu.p, m.pb - mu.pb, m.z - mu.z};
    auto it = index_[k].find(q);
    return it == index_[k].end() ? -1 : it->second;
  }
  const SymbolicPolynomial& equation(int k) const { return equations_[k]; }

 private:
  const std::array<SymbolicPolynomial, 3>& equations_;
  std::array<std::map<Monomial, int>, 3> index_;
};

std::vector<RealRow> RealRowsOfOrbit(const EquationIndex& eqs, const Row& g) {
  const Row gs = SigmaRow(g);
  const bool fixed_orbit = gs == g;
  const int sign = kSigmaSign[g.equation];
  std::set<Monomial> reps;
  for (const Row& r : {g, gs}) {
    for (const auto& [m, c] : eqs.equation(r.equation)) {
      reps.insert(Representative(m * r.multiplier));
    }
  }
  std::vector<RealRow> rows;
  for (int which = fixed_orbit ? 2 : 0; which < (fixed_orbit ? 3 : 2);
       ++which) {
    RealRow row{g, which, {}};
    for (const Monomial& rep : reps) {
      const bool fixed = rep == Sigma(rep);
      const int j1 = eqs.Find(g.equation, rep, g.multiplier);
      const int j2 = eqs.Find(gs.equation, rep, gs.multiplier);
      for (int part = 0; part < (fixed ? 1 : 2); ++part) {
        RealEntry entry{{rep, part}, {}};
        if (which == 2) {
          // h = i g: Re h = -Im g, Im h = Re g.
          if (j1 >= 0) {
            entry.terms.push_back(
                {g.equation, j1, part == 0 ? 1 : 0, part == 0 ? -1.0 : 1.0});
          }
        } else if (which == 0) {
          // h1_m = (g_m + sign c'_m) / 2 with c' the coefficients of
          // sigma(mu) f_k'.
          if (j1 >= 0) entry.terms.push_back({g.equation, j1, part, 0.5});
          if (j2 >= 0) {
            entry.terms.push_back({gs.equation, j2, part, 0.5 * sign});
          }
        } else {
          // h2_m = -i (g_m - sign c'_m) / 2: Re = Im(.) / 2, Im = -Re(.) / 2.
          const int p = part == 0 ? 1 : 0;
          const double f = part == 0 ? 0.5 : -0.5;
          if (j1 >= 0) entry.terms.push_back({g.equation, j1, p, f});
          if (j2 >= 0) entry.terms.push_back({gs.equation, j2, p, -f * sign});
        }
        if (!entry.terms.empty()) row.entries.push_back(entry);
      }
    }
    rows.push_back(row);
  }
  return rows;
}

uint64_t EntryValue(const RealEntry& e, const NumericCoefficients& c) {
  uint64_t v = 0;
  for (const Contribution& t : e.terms) {
    v = (v + MulMod(DyadicToField(t.factor),
                    c.value[t.equation][t.coefficient][t.part])) %
        kPrime;
  }
  return v;
}

class RealTemplate {
 public:
  RealTemplate(const NumericCoefficients& coefficients,
               const std::vector<Monomial>& basis)
      : coefficients_(coefficients) {
    for (const Monomial& b : basis) AddOrbit(b, &basis_columns_);
    std::set<Monomial> basis_set(basis.begin(), basis.end());
    for (const Monomial& b : basis) {
      for (int shift : {1, -1}) {
        const Monomial m = b * Monomial{0, 0, shift};
        if (!basis_set.count(m)) AddOrbit(m, &reducible_columns_);
      }
    }
  }

  const std::vector<ColumnKey>& reducible() const { return reducible_columns_; }
  const std::vector<ColumnKey>& basis() const { return basis_columns_; }

  std::vector<ColumnKey> ExcessColumns(const std::vector<RealRow>& rows) const {
    std::set<ColumnKey> known(reducible_columns_.begin(),
                              reducible_columns_.end());
    known.insert(basis_columns_.begin(), basis_columns_.end());
    std::set<ColumnKey> excess;
    for (const RealRow& r : rows) {
      for (const RealEntry& e : r.entries) {
        if (!known.count(e.column)) excess.insert(e.column);
      }
    }
    std::vector<ColumnKey> out(excess.begin(), excess.end());
    std::sort(out.begin(), out.end(),
              [](const ColumnKey& a, const ColumnKey& b) {
                const int da = a.first.degree() + std::abs(a.first.z);
                const int db = b.first.degree() + std::abs(b.first.z);
                if (da != db) return da > db;
                return b < a;
              });
    return out;
  }

  struct Rank {
    bool reducible_ok = false;
    std::vector<ColumnKey> excess_pivots;
    int num_excess = 0;
    int rank = 0;
  };

  // Elimination over GF(p) with the columns excess, reducible(, basis).
  Rank Eliminate(const std::vector<RealRow>& rows, bool with_basis,
                 bool stop_early) const {
    const std::vector<ColumnKey> excess = ExcessColumns(rows);
    std::map<ColumnKey, int> column;
    for (const ColumnKey& c : excess) column.emplace(c, column.size());
    for (const ColumnKey& c : reducible_columns_)
      column.emplace(c, column.size());
    const int num_er = static_cast<int>(column.size());
    if (with_basis) {
      for (const ColumnKey& c : basis_columns_)
        column.emplace(c, column.size());
    }
    const int num_cols = static_cast<int>(column.size());
    const int num_rows = static_cast<int>(rows.size());
    std::vector<uint64_t> a(static_cast<size_t>(num_rows) * num_cols, 0);
    for (int i = 0; i < num_rows; ++i) {
      for (const RealEntry& e : rows[i].entries) {
        auto it = column.find(e.column);
        if (it != column.end()) {
          a[i * num_cols + it->second] = EntryValue(e, coefficients_);
        }
      }
    }
    Rank result;
    result.num_excess = static_cast<int>(excess.size());
    int rank = 0, reducible_pivots = 0;
    for (int col = 0; col < num_cols && rank < num_rows; ++col) {
      int pivot = -1;
      for (int i = rank; i < num_rows; ++i) {
        if (a[i * num_cols + col] != 0) {
          pivot = i;
          break;
        }
      }
      const bool is_reducible = col >= result.num_excess && col < num_er;
      if (pivot < 0) {
        if (is_reducible && stop_early) break;
        continue;
      }
      if (col < result.num_excess) result.excess_pivots.push_back(excess[col]);
      if (is_reducible) ++reducible_pivots;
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
    result.reducible_ok =
        reducible_pivots == static_cast<int>(reducible_columns_.size());
    result.rank = rank;
    return result;
  }

  bool Feasible(const std::vector<RealRow>& rows) const {
    return Eliminate(rows, false, true).reducible_ok;
  }

 private:
  static void AddOrbit(const Monomial& m, std::vector<ColumnKey>* columns) {
    const Monomial rep = Representative(m);
    const ColumnKey r{rep, 0}, s{rep, 1};
    if (std::find(columns->begin(), columns->end(), r) != columns->end())
      return;
    columns->push_back(r);
    if (rep != Sigma(rep)) columns->push_back(s);
  }

  const NumericCoefficients& coefficients_;
  std::vector<ColumnKey> basis_columns_;
  std::vector<ColumnKey> reducible_columns_;
};

std::vector<RealRow> GreedyRemoval(const RealTemplate& tmpl,
                                   const std::vector<RealRow>& order) {
  std::vector<RealRow> kept = order;
  for (const RealRow& candidate : order) {
    std::vector<RealRow> trial;
    for (const RealRow& r : kept) {
      if (!(r == candidate)) trial.push_back(r);
    }
    if (trial.size() < kept.size() && tmpl.Feasible(trial)) kept = trial;
  }
  return kept;
}

}  // namespace

// Finds the template for a basis; writes it to stdout when `emit`. Returns
// the number of rows, or -1.
int Generate(const std::array<Monomial, 2>& excluded, bool emit) {
  std::array<SymbolicPolynomial, 3> equations;
  for (int k = 0; k < 3; ++k) equations[k] = BuildEquation(k);
  if (!CheckSigmaSymmetry(equations)) {
    std::fprintf(stderr, "sigma does not map the equations as expected\n");
    return -1;
  }
  const EquationIndex eqs(equations);
  const CoefficientForms forms = BuildCoefficientForms(equations);

  std::mt19937_64 rng(20100503);
  std::uniform_int_distribution<uint64_t> dist(1, kPrime - 1);
  auto random_instance = [&]() {
    std::array<uint64_t, 36> m;
    for (uint64_t& v : m) v = dist(rng);
    return EvaluateForms(forms, m);
  };
  const NumericCoefficients numeric = random_instance();
  const NumericCoefficients numeric2 = random_instance();
  const std::vector<Monomial> basis = QuotientBasis(excluded);
  const RealTemplate tmpl(numeric, basis);

  // Candidate rows: real rows of every sigma-orbit of multiples whose
  // monomials lie in the box {a + b <= max_degree, |c| <= max_z}.
  std::vector<RealRow> candidates;
  for (int max_degree = 3; max_degree <= 9 && candidates.empty();
       ++max_degree) {
    for (int max_z = 2; max_z <= 6 && candidates.empty(); ++max_z) {
      std::vector<RealRow> box;
      for (int k = 0; k < 3; ++k) {
        for (int a = 0; a <= max_degree; ++a) {
          for (int b = 0; a + b <= max_degree; ++b) {
            for (int c = -max_z - 3; c <= max_z + 3; ++c) {
              const Row g{k, Monomial{a, b, c}};
              if (SigmaRow(g) < g) continue;  // listed with its partner
              bool inside = true;
              for (const auto& [m, coeff] : equations[k]) {
                const Monomial t = m * g.multiplier;
                inside = inside && t.degree() <= max_degree &&
                         std::abs(t.z) <= max_z;
              }
              if (!inside) continue;
              for (RealRow& r : RealRowsOfOrbit(eqs, g)) box.push_back(r);
            }
          }
        }
      }
      const bool feasible = tmpl.Feasible(box);
      if (emit) {
        std::fprintf(stderr, "box degree %d, |z| <= %d: %zu rows, %s\n",
                     max_degree, max_z, box.size(),
                     feasible ? "feasible" : "not feasible");
      }
      if (!feasible) continue;
      // The basis must stay independent modulo the rows.
      if (tmpl.Eliminate(box, true, false).rank !=
          tmpl.Eliminate(box, false, false).rank) {
        std::fprintf(stderr, "the basis is not independent\n");
        return -1;
      }
      candidates = box;
    }
  }
  if (candidates.empty()) {
    std::fprintf(stderr, "no feasible template found\n");
    return -1;
  }

  // Greedy removal, largest multipliers first.
  std::vector<RealRow> order = candidates;
  std::stable_sort(order.begin(), order.end(),
                   [](const RealRow& a, const RealRow& b) {
                     return a.weight() > b.weight();
                   });
  std::vector<RealRow> rows = GreedyRemoval(tmpl, order);
  if (emit) std::fprintf(stderr, "greedy removal: %zu rows\n", rows.size());
  std::sort(rows.begin(), rows.end());

  // Excess columns that are not pivots are combinations of the pivot ones;
  // they are dropped. Check the pivots on a second random instance.
  const RealTemplate::Rank rank = tmpl.Eliminate(rows, false, false);
  const RealTemplate check(numeric2, basis);
  const RealTemplate::Rank rank2 = check.Eliminate(rows, false, false);
  if (!rank.reducible_ok || !rank2.reducible_ok ||
      rank.excess_pivots != rank2.excess_pivots) {
    std::fprintf(stderr, "template fails on a second random instance\n");
    return -1;
  }
  const int num_excess = static_cast<int>(rank.excess_pivots.size());
  const int num_reducible = static_cast<int>(tmpl.reducible().size());
  const int num_basis = static_cast<int>(tmpl.basis().size());
  const int num_rows = static_cast<int>(rows.size());
  if (num_rows != num_excess + num_reducible || num_basis != 28) {
    std::fprintf(stderr, "template is not square: %d rows, %d + %d columns\n",
                 num_rows, num_excess, num_reducible);
    return -1;
  }
  if (!emit) return num_rows;
  std::map<ColumnKey, int> column_index;
  std::vector<ColumnKey> columns = rank.excess_pivots;
  columns.insert(columns.end(), tmpl.reducible().begin(),
                 tmpl.reducible().end());
  columns.insert(columns.end(), tmpl.basis().begin(), tmpl.basis().end());
  for (size_t i = 0; i < columns.size(); ++i) column_index[columns[i]] = i;
  const int first_basis = num_excess + num_reducible;

  std::printf(
      "// AUTOGENERATED by tools/generate_sdwls_template.cc. DO NOT EDIT.\n"
      "// Regenerate: rangepose_generate_template > "
      "globalinit/src/sdwls_template.inc\n"
      "// (tests/tools/template_generator_test.cc checks this file is up to "
      "date).\n"
      "//\n"
      "// Real elimination template for the SD-WLS stationarity conditions in\n"
      "// toric coordinates (P, Pb, z): F = 1/2 n^T H n,\n"
      "// n = [P Pb, P/z, Pb z, P, Pb, z, 1/z, 1], equations f0 = dF/dP,\n"
      "// f1 = dF/dPb, f2 = z dF/dz. Columns are the real functions\n"
      "// r_m = m + sigma(m), s_m = i (m - sigma(m)) of sigma-orbits of\n"
      "// monomials; the action matrix is multiplication by cos(theta).\n"
      "// Template: %d rows x %zu columns (%d excess, %d reducible, %d "
      "basis).\n\n",
      num_rows, columns.size(), num_excess, num_reducible, num_basis);
  std::printf(
      "namespace rangepose {\nnamespace internal {\nnamespace sdwls_template "
      "{\n\n");
  std::printf("constexpr int kNumRows = %d;\n", num_rows);
  std::printf("constexpr int kNumExcess = %d;\n", num_excess);
  std::printf("constexpr int kNumReducible = %d;\n", num_reducible);
  std::printf("constexpr int kNumBasis = %d;\n", num_basis);
  std::printf("constexpr int kNumColumns = %zu;\n\n", columns.size());

  std::printf(
      "// Complex coefficient `coefficient` of equation `equation` is the sum\n"
      "// of factor * H(h_row, h_col) over its terms.\n"
      "struct CoefficientTerm {\n"
      "  int equation, coefficient, h_row, h_col, factor;\n};\n"
      "constexpr CoefficientTerm kCoefficientTerms[] = {\n");
  for (int k = 0; k < 3; ++k) {
    int j = 0;
    for (const auto& [m, coeff] : equations[k]) {
      for (const auto& [idx, factor] : coeff) {
        const auto [a, b] = SymEntry(idx);
        std::printf("    {%d, %d, %d, %d, %d},  // %s\n", k, j, a, b, factor,
                    MonomialName(m).c_str());
      }
      ++j;
    }
  }
  std::printf("};\nconstexpr int kNumCoefficients[3] = {%zu, %zu, %zu};\n\n",
              equations[0].size(), equations[1].size(), equations[2].size());

  std::printf(
      "// Template entry (row, column) = sum over terms of\n"
      "// factor * (part == 0 ? Re : Im) c_{equation, coefficient}.\n"
      "struct TemplateTerm {\n"
      "  int row, column, equation, coefficient, part;\n  double factor;\n};\n"
      "constexpr TemplateTerm kTemplateTerms[] = {\n");
  size_t num_terms = 0;
  for (int i = 0; i < num_rows; ++i) {
    const RealRow& r = rows[i];
    static const char* kWhich[] = {"(g + sigma g) / 2", "(g - sigma g) / 2i",
                                   "i g"};
    std::printf("    // row %d: %s, g = %s * f%d\n", i, kWhich[r.which],
                MonomialName(r.g.multiplier).c_str(), r.g.equation);
    for (const RealEntry& e : r.entries) {
      auto it = column_index.find(e.column);
      if (it == column_index.end()) continue;  // a dropped dependent column
      for (const Contribution& t : e.terms) {
        std::printf("    {%d, %d, %d, %d, %d, %.4g},\n", i, it->second,
                    t.equation, t.coefficient, t.part, t.factor);
        ++num_terms;
      }
    }
  }
  std::printf("};\nconstexpr int kNumTemplateTerms = %zu;\n\n", num_terms);

  // Column of r_m or s_m for any monomial m, with the factor relating them:
  // s_{sigma m} = -s_m, r_m = 2 m for a fixed m, s_m = 0 for a fixed m.
  auto real_column = [&](const Monomial& m, int part, double* factor) {
    const Monomial rep = Representative(m);
    const bool fixed = rep == Sigma(rep);
    *factor = 1.0;
    if (part == 1 && fixed) *factor = 0.0;
    if (part == 1 && !fixed && m != rep) *factor = -1.0;
    if (part == 0 && fixed) *factor = 2.0;
    auto it = column_index.find({rep, fixed ? 0 : part});
    return it == column_index.end() ? -1 : it->second;
  };

  // cos(theta) r_m = (r_{zm} + r_{m/z}) / 2, cos(theta) s_m =
  // (s_{zm} + s_{m/z}) / 2, and cos(theta) m = (zm + m/z) / 2 = r_{zm} / 2 for
  // a fixed m.
  std::printf(
      "// cos(theta) * (basis function `basis`) = sum of factor * (column\n"
      "// `column`); a reducible column when column < kNumExcess +\n"
      "// kNumReducible.\n"
      "struct ActionTerm {\n  int basis, column;\n  double factor;\n};\n"
      "constexpr ActionTerm kActionTerms[] = {\n");
  size_t num_action = 0;
  for (int j = 0; j < num_basis; ++j) {
    const ColumnKey& col = columns[first_basis + j];
    const bool fixed = col.first == Sigma(col.first);
    std::vector<std::pair<int, double>> terms;
    if (fixed) {
      double f = 0.0;
      terms.push_back(
          {real_column(col.first * Monomial{0, 0, 1}, 0, &f), 0.5 * f});
    } else {
      for (int shift : {1, -1}) {
        double f = 0.0;
        const int c =
            real_column(col.first * Monomial{0, 0, shift}, col.second, &f);
        if (f != 0.0) terms.push_back({c, 0.5 * f});
      }
    }
    for (const auto& [c, f] : terms) {
      if (c < 0 || c < num_excess) {
        std::fprintf(stderr, "internal error: action leaves the columns\n");
        return -1;
      }
      std::printf("    {%d, %d, %.4g},  // %s of %s\n", j, c, f,
                  col.second == 0 ? "r" : "s", MonomialName(col.first).c_str());
      ++num_action;
    }
  }
  std::printf("};\nconstexpr int kNumActionTerms = %zu;\n\n", num_action);

  // The solution from an eigenvector v of basis functions (v_1 = 1):
  // x = r_P / 2, y = -s_P / 2, cos = r_z / 2, sin = -s_z / 2.
  auto print_index = [&](const char* name, const Monomial& m, int part) {
    double f = 0.0;
    const int c = real_column(m, part, &f);
    std::printf("constexpr int kBasis%s = %d;\n", name, c - first_basis);
    std::printf("constexpr double kFactor%s = %.1f;  // %s_%s = factor * v\n",
                name, f, part == 0 ? "r" : "s", MonomialName(m).c_str());
  };
  std::printf("// Basis functions that carry the solution.\n");
  print_index("One", {0, 0, 0}, 0);
  print_index("RP", {1, 0, 0}, 0);
  print_index("SP", {1, 0, 0}, 1);
  print_index("RZ", {0, 0, 1}, 0);
  print_index("SZ", {0, 0, 1}, 1);
  std::printf(
      "\n}  // namespace sdwls_template\n}  // namespace internal\n}  // "
      "namespace rangepose\n");
  std::fprintf(stderr,
               "template: %d x %zu (%d excess, %d reducible, %d basis), %zu "
               "terms\n",
               num_rows, columns.size(), num_excess, num_reducible, num_basis,
               num_terms);
  return num_rows;
}

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--search-basis") {
    std::vector<Monomial> level1;
    for (int a = 0; a <= 3; ++a) {
      for (int b = 0; a + b <= 3; ++b) level1.push_back({a, b, 1});
    }
    for (size_t i = 0; i < level1.size(); ++i) {
      for (size_t j = i + 1; j < level1.size(); ++j) {
        const int rows = Generate({level1[i], level1[j]}, false);
        std::fprintf(stderr, "without %s, %s: %d rows\n",
                     MonomialName(level1[i]).c_str(),
                     MonomialName(level1[j]).c_str(), rows);
      }
    }
    return 0;
  }
  return Generate(kLevel1Excluded, true) > 0 ? 0 : 1;
}
