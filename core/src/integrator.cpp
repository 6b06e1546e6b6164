#include "aga/integrator.hpp"

#include <initializer_list>

namespace aga {

std::optional<IntegratorMethod> integrator_method_from_name(std::string_view n) {
    if (n == "rkf45") return IntegratorMethod::rkf45;
    if (n == "rkf56") return IntegratorMethod::rkf56;
    if (n == "rkf78") return IntegratorMethod::rkf78;
    if (n == "rk87dp") return IntegratorMethod::rk87dp;
    if (n == "rk4") return IntegratorMethod::rk4;
    return std::nullopt;
}

std::string integrator_method_name(IntegratorMethod m) {
    switch (m) {
        case IntegratorMethod::rkf45:
            return "rkf45";
        case IntegratorMethod::rkf56:
            return "rkf56";
        case IntegratorMethod::rkf78:
            return "rkf78";
        case IntegratorMethod::rk87dp:
            return "rk87dp";
        case IntegratorMethod::rk4:
            return "rk4";
    }
    return "?";
}

namespace {

void set_row(ButcherTableau& t, int row, std::initializer_list<double> values) {
    int j = 0;
    for (double v : values) t.a[row][j++] = v;
}

void set(std::array<double, ButcherTableau::max_stages>& dst, std::initializer_list<double> values) {
    int j = 0;
    for (double v : values) dst[j++] = v;
}

// Fehlberg (1969), NASA TR R-315: RKF4(5). The 5th-order solution is propagated.
ButcherTableau make_rkf45() {
    ButcherTableau t;
    t.stages = 6;
    t.order_propagated = 5;
    t.order_embedded = 4;
    set(t.c, {0.0, 1.0 / 4, 3.0 / 8, 12.0 / 13, 1.0, 1.0 / 2});
    set_row(t, 1, {1.0 / 4});
    set_row(t, 2, {3.0 / 32, 9.0 / 32});
    set_row(t, 3, {1932.0 / 2197, -7200.0 / 2197, 7296.0 / 2197});
    set_row(t, 4, {439.0 / 216, -8.0, 3680.0 / 513, -845.0 / 4104});
    set_row(t, 5, {-8.0 / 27, 2.0, -3544.0 / 2565, 1859.0 / 4104, -11.0 / 40});
    set(t.b, {16.0 / 135, 0.0, 6656.0 / 12825, 28561.0 / 56430, -9.0 / 50, 2.0 / 55});
    set(t.b_hat, {25.0 / 216, 0.0, 1408.0 / 2565, 2197.0 / 4104, -1.0 / 5, 0.0});
    return t;
}

// The classical fourth-order method (Kutta, 1901; c = 0, 1/2, 1/2, 1, weights 1/6, 1/3, 1/3, 1/6),
// propagated, with a fifth stage at the end of the step (t + h, y_1) and the embedded solution
// b_hat = (1/6, 1/3, 1/3, 0, 1/6). b_hat meets the four third-order conditions
// (sum b = 1, sum b c = 1/2, sum b c^2 = 1/3, sum b a c = 1/6; Hairer, Norsett and Wanner,
// Solving ODEs I, Table II.2.1): with the fifth stage's a-row = b, sum_j a_5j c_j = 1/2, so
// sum b_hat a c = (1/3)(1/4) + (1/6)(1/2) = 1/6. The error estimate is h (k_4 - k_5) / 6. The
// fifth stage is the derivative at the step's end with the step's command, which the simulator
// needs there anyway (the instant's outputs): on a step whose command changes at each instant, 5
// evaluations with the outputs' (the first stage, three, the fifth) against 7 for RKF4(5) (six
// stages and the outputs) and 14 for RKF7(8).
ButcherTableau make_rk4() {
    ButcherTableau t;
    t.stages = 5;
    t.order_propagated = 4;
    t.order_embedded = 3;
    t.fsal = true;
    set(t.c, {0.0, 1.0 / 2, 1.0 / 2, 1.0, 1.0});
    set_row(t, 1, {1.0 / 2});
    set_row(t, 2, {0.0, 1.0 / 2});
    set_row(t, 3, {0.0, 0.0, 1.0});
    set_row(t, 4, {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6});
    set(t.b, {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6, 0.0});
    set(t.b_hat, {1.0 / 6, 1.0 / 3, 1.0 / 3, 0.0, 1.0 / 6});
    return t;
}

// Fehlberg (1968), NASA TR R-287: RKF5(6), 8 stages. The 6th-order solution is propagated.
ButcherTableau make_rkf56() {
    ButcherTableau t;
    t.stages = 8;
    t.order_propagated = 6;
    t.order_embedded = 5;
    set(t.c, {0.0, 1.0 / 6, 4.0 / 15, 2.0 / 3, 4.0 / 5, 1.0, 0.0, 1.0});
    set_row(t, 1, {1.0 / 6});
    set_row(t, 2, {4.0 / 75, 16.0 / 75});
    set_row(t, 3, {5.0 / 6, -8.0 / 3, 5.0 / 2});
    set_row(t, 4, {-8.0 / 5, 144.0 / 25, -4.0, 16.0 / 25});
    set_row(t, 5, {361.0 / 320, -18.0 / 5, 407.0 / 128, -11.0 / 80, 55.0 / 128});
    set_row(t, 6, {-11.0 / 640, 0.0, 11.0 / 256, -11.0 / 160, 11.0 / 256, 0.0});
    set_row(t, 7, {93.0 / 640, -18.0 / 5, 803.0 / 256, -11.0 / 160, 99.0 / 256, 0.0, 1.0});
    set(t.b, {7.0 / 1408, 0.0, 1125.0 / 2816, 9.0 / 32, 125.0 / 768, 0.0, 5.0 / 66, 5.0 / 66});
    set(t.b_hat, {31.0 / 384, 0.0, 1125.0 / 2816, 9.0 / 32, 125.0 / 768, 5.0 / 66, 0.0, 0.0});
    return t;
}

// Fehlberg (1968), NASA TR R-287: RKF7(8), 13 stages. The 8th-order solution is propagated.
ButcherTableau make_rkf78() {
    ButcherTableau t;
    t.stages = 13;
    t.order_propagated = 8;
    t.order_embedded = 7;
    set(t.c, {0.0, 2.0 / 27, 1.0 / 9, 1.0 / 6, 5.0 / 12, 1.0 / 2, 5.0 / 6, 1.0 / 6, 2.0 / 3, 1.0 / 3, 1.0,
              0.0, 1.0});
    set_row(t, 1, {2.0 / 27});
    set_row(t, 2, {1.0 / 36, 1.0 / 12});
    set_row(t, 3, {1.0 / 24, 0.0, 1.0 / 8});
    set_row(t, 4, {5.0 / 12, 0.0, -25.0 / 16, 25.0 / 16});
    set_row(t, 5, {1.0 / 20, 0.0, 0.0, 1.0 / 4, 1.0 / 5});
    set_row(t, 6, {-25.0 / 108, 0.0, 0.0, 125.0 / 108, -65.0 / 27, 125.0 / 54});
    set_row(t, 7, {31.0 / 300, 0.0, 0.0, 0.0, 61.0 / 225, -2.0 / 9, 13.0 / 900});
    set_row(t, 8, {2.0, 0.0, 0.0, -53.0 / 6, 704.0 / 45, -107.0 / 9, 67.0 / 90, 3.0});
    set_row(t, 9,
            {-91.0 / 108, 0.0, 0.0, 23.0 / 108, -976.0 / 135, 311.0 / 54, -19.0 / 60, 17.0 / 6, -1.0 / 12});
    set_row(t, 10,
            {2383.0 / 4100, 0.0, 0.0, -341.0 / 164, 4496.0 / 1025, -301.0 / 82, 2133.0 / 4100, 45.0 / 82,
             45.0 / 164, 18.0 / 41});
    set_row(t, 11,
            {3.0 / 205, 0.0, 0.0, 0.0, 0.0, -6.0 / 41, -3.0 / 205, -3.0 / 41, 3.0 / 41, 6.0 / 41, 0.0});
    set_row(t, 12,
            {-1777.0 / 4100, 0.0, 0.0, -341.0 / 164, 4496.0 / 1025, -289.0 / 82, 2193.0 / 4100, 51.0 / 82,
             33.0 / 164, 12.0 / 41, 0.0, 1.0});
    set(t.b, {0.0, 0.0, 0.0, 0.0, 0.0, 34.0 / 105, 9.0 / 35, 9.0 / 35, 9.0 / 280, 9.0 / 280, 0.0, 41.0 / 840,
              41.0 / 840});
    set(t.b_hat, {41.0 / 840, 0.0, 0.0, 0.0, 0.0, 34.0 / 105, 9.0 / 35, 9.0 / 35, 9.0 / 280, 9.0 / 280,
                  41.0 / 840, 0.0, 0.0});
    return t;
}

// Prince and Dormand (1981), "High order embedded Runge-Kutta formulae", RK8(7)13M. The 8th-order
// solution is propagated.
ButcherTableau make_rk87dp() {
    ButcherTableau t;
    t.stages = 13;
    t.order_propagated = 8;
    t.order_embedded = 7;
    set(t.c, {0.0, 1.0 / 18, 1.0 / 12, 1.0 / 8, 5.0 / 16, 3.0 / 8, 59.0 / 400, 93.0 / 200,
              5490023248.0 / 9719169821.0, 13.0 / 20, 1201146811.0 / 1299019798.0, 1.0, 1.0});
    set_row(t, 1, {1.0 / 18});
    set_row(t, 2, {1.0 / 48, 1.0 / 16});
    set_row(t, 3, {1.0 / 32, 0.0, 3.0 / 32});
    set_row(t, 4, {5.0 / 16, 0.0, -75.0 / 64, 75.0 / 64});
    set_row(t, 5, {3.0 / 80, 0.0, 0.0, 3.0 / 16, 3.0 / 20});
    set_row(t, 6,
            {29443841.0 / 614563906.0, 0.0, 0.0, 77736538.0 / 692538347.0, -28693883.0 / 1125000000.0,
             23124283.0 / 1800000000.0});
    set_row(t, 7,
            {16016141.0 / 946692911.0, 0.0, 0.0, 61564180.0 / 158732637.0, 22789713.0 / 633445777.0,
             545815736.0 / 2771057229.0, -180193667.0 / 1043307555.0});
    set_row(t, 8,
            {39632708.0 / 573591083.0, 0.0, 0.0, -433636366.0 / 683701615.0, -421739975.0 / 2616292301.0,
             100302831.0 / 723423059.0, 790204164.0 / 839813087.0, 800635310.0 / 3783071287.0});
    set_row(t, 9,
            {246121993.0 / 1340847787.0, 0.0, 0.0, -37695042795.0 / 15268766246.0,
             -309121744.0 / 1061227803.0, -12992083.0 / 490766935.0, 6005943493.0 / 2108947869.0,
             393006217.0 / 1396673457.0, 123872331.0 / 1001029789.0});
    set_row(t, 10,
            {-1028468189.0 / 846180014.0, 0.0, 0.0, 8478235783.0 / 508512852.0, 1311729495.0 / 1432422823.0,
             -10304129995.0 / 1701304382.0, -48777925059.0 / 3047939560.0, 15336726248.0 / 1032824649.0,
             -45442868181.0 / 3398467696.0, 3065993473.0 / 597172653.0});
    set_row(t, 11,
            {185892177.0 / 718116043.0, 0.0, 0.0, -3185094517.0 / 667107341.0, -477755414.0 / 1098053517.0,
             -703635378.0 / 230739211.0, 5731566787.0 / 1027545527.0, 5232866602.0 / 850066563.0,
             -4093664535.0 / 808688257.0, 3962137247.0 / 1805957418.0, 65686358.0 / 487910083.0});
    set_row(t, 12,
            {403863854.0 / 491063109.0, 0.0, 0.0, -5068492393.0 / 434740067.0, -411421997.0 / 543043805.0,
             652783627.0 / 914296604.0, 11173962825.0 / 925320556.0, -13158990841.0 / 6184727034.0,
             3936647629.0 / 1978049680.0, -160528059.0 / 685178525.0, 248638103.0 / 1413531060.0, 0.0});
    set(t.b, {14005451.0 / 335480064.0, 0.0, 0.0, 0.0, 0.0, -59238493.0 / 1068277825.0,
              181606767.0 / 758867731.0, 561292985.0 / 797845732.0, -1041891430.0 / 1371343529.0,
              760417239.0 / 1151165299.0, 118820643.0 / 751138087.0, -528747749.0 / 2220607170.0, 1.0 / 4});
    set(t.b_hat, {13451932.0 / 455176623.0, 0.0, 0.0, 0.0, 0.0, -808719846.0 / 976000145.0,
                  1757004468.0 / 5645159321.0, 656045339.0 / 265891186.0, -3867574721.0 / 1518517206.0,
                  465885868.0 / 322736535.0, 53011238.0 / 667516719.0, 2.0 / 45, 0.0});
    return t;
}

}  // namespace

const ButcherTableau& butcher_tableau(IntegratorMethod m) {
    static const ButcherTableau rkf45 = make_rkf45(), rkf56 = make_rkf56(), rkf78 = make_rkf78(),
                                rk87dp = make_rk87dp(), rk4 = make_rk4();
    switch (m) {
        case IntegratorMethod::rkf45:
            return rkf45;
        case IntegratorMethod::rkf56:
            return rkf56;
        case IntegratorMethod::rkf78:
            return rkf78;
        case IntegratorMethod::rk87dp:
            return rk87dp;
        case IntegratorMethod::rk4:
            return rk4;
    }
    return rkf78;
}

}  // namespace aga
