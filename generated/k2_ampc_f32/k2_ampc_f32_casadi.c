/* How to prefix internal symbols */
#ifdef CASADI_CODEGEN_PREFIX
  #define CASADI_NAMESPACE_CONCAT(NS, ID) _CASADI_NAMESPACE_CONCAT(NS, ID)
  #define _CASADI_NAMESPACE_CONCAT(NS, ID) NS ## ID
  #define CASADI_PREFIX(ID) CASADI_NAMESPACE_CONCAT(CODEGEN_PREFIX, ID)
#else
  #define CASADI_PREFIX(ID) k2_ampc_f32_casadi_ ## ID
#endif

#include <math.h>

#ifndef casadi_real
#define casadi_real float
#endif

#ifndef casadi_int
#define casadi_int int
#endif

/* Add prefix to internal symbols */
#define casadi_f0 CASADI_PREFIX(f0)
#define casadi_f1 CASADI_PREFIX(f1)
#define casadi_fabs CASADI_PREFIX(fabs)
#define casadi_fmax CASADI_PREFIX(fmax)
#define casadi_fmin CASADI_PREFIX(fmin)
#define casadi_s0 CASADI_PREFIX(s0)
#define casadi_s1 CASADI_PREFIX(s1)
#define casadi_sq CASADI_PREFIX(sq)

/* Symbol visibility in DLLs */
#ifndef CASADI_SYMBOL_EXPORT
  #if defined(_WIN32) || defined(__WIN32__) || defined(__CYGWIN__)
    #if defined(STATIC_LINKED)
      #define CASADI_SYMBOL_EXPORT
    #else
      #define CASADI_SYMBOL_EXPORT __declspec(dllexport)
    #endif
  #elif defined(__GNUC__) && defined(GCC_HASCLASSVISIBILITY)
    #define CASADI_SYMBOL_EXPORT __attribute__ ((visibility ("default")))
  #else
    #define CASADI_SYMBOL_EXPORT
  #endif
#endif

casadi_real casadi_fabs(casadi_real x) {
/* Pre-c99 compatibility */
#if __STDC_VERSION__ < 199901L
  return x>0 ? x : -x;
#else
  return fabsf(x);
#endif
}

casadi_real casadi_sq(casadi_real x) { return x*x;}

casadi_real casadi_fmax(casadi_real x, casadi_real y) {
/* Pre-c99 compatibility */
#if __STDC_VERSION__ < 199901L
  return x>y ? x : y;
#else
  return fmaxf(x, y);
#endif
}

casadi_real casadi_fmin(casadi_real x, casadi_real y) {
/* Pre-c99 compatibility */
#if __STDC_VERSION__ < 199901L
  return x<y ? x : y;
#else
  return fminf(x, y);
#endif
}

/* Configuration this file was compiled with */
CASADI_SYMBOL_EXPORT void k2_ampc_f32_casadi_casadi_version(int* major, int* minor, int* patch) {
  *major = 3;
  *minor = 8;
  *patch = 2;
}
CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_casadi_int_size(void) { return (int) sizeof(casadi_int); }
CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_casadi_real_size(void) { return (int) sizeof(casadi_real); }

static const casadi_int casadi_s0[3] = {7, 1, 1};
static const casadi_int casadi_s1[3] = {1, 1, 1};

/* k2_ampc_f32_casadi_step:(x[7],u_dz_ma,gamma,eps_norm,est_deadband_bar,pole_init,gain_init_bar_per_ma,pole_min,pole_max,gain_min_bar_per_ma,gain_max_bar_per_ma,q_p,r_w,q_int,q_int_max_bar_s,p_meas_min_bar,p_meas_max_bar,p_meas,p_ref)->(x_next[7],u,status,w,pole_hat,gain_hat,integral,p_used,pred_error) */
static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  (void)iw; (void)w; (void)mem;
  casadi_real a00, a01, a02, a03, a04, a05, a06, a07, a08, a09, a10, a11;
  casadi_real a12, a13, a14, a15, a16, a17, a18, a19, a20, a21, a22, a23;
  casadi_real a24, a25, a26, a27, a28, a29;
  a00=0.0e+00f;
  a01=arg[1]? arg[1][0] : 0;
  a02=(a00<=a01);
  a03=1.0e+03f;
  a04=(a01<a03);
  a02=(a02&&a04);
  a04=arg[2]? arg[2][0] : 0;
  a05=(a00<a04);
  a06=1.0e+00f;
  a07=(a04<=a06);
  a05=(a05&&a07);
  a02=(a02&&a05);
  a05=arg[3]? arg[3][0] : 0;
  a07=(a00<a05);
  a08=(a05<=a06);
  a07=(a07&&a08);
  a02=(a02&&a07);
  a07=arg[4]? arg[4][0] : 0;
  a08=(a00<=a07);
  a09=4.2e+01f;
  a10=(a07<=a09);
  a08=(a08&&a10);
  a02=(a02&&a08);
  a08=arg[5]? arg[5][0] : 0;
  a10=(a00<a08);
  a11=(a08<a06);
  a10=(a10&&a11);
  a02=(a02&&a10);
  a10=arg[6]? arg[6][0] : 0;
  a11=(a00<a10);
  a12=(a10<=a06);
  a11=(a11&&a12);
  a02=(a02&&a11);
  a11=arg[7]? arg[7][0] : 0;
  a12=(a00<a11);
  a13=(a11<a06);
  a12=(a12&&a13);
  a02=(a02&&a12);
  a12=arg[8]? arg[8][0] : 0;
  a13=(a00<a12);
  a14=(a12<a06);
  a13=(a13&&a14);
  a02=(a02&&a13);
  a13=arg[9]? arg[9][0] : 0;
  a14=(a00<a13);
  a15=(a13<=a06);
  a14=(a14&&a15);
  a02=(a02&&a14);
  a14=arg[10]? arg[10][0] : 0;
  a15=(a00<a14);
  a06=(a14<=a06);
  a15=(a15&&a06);
  a02=(a02&&a15);
  a15=arg[11]? arg[11][0] : 0;
  a06=(a00<a15);
  a16=1.0e+12f;
  a17=(a15<=a16);
  a06=(a06&&a17);
  a02=(a02&&a06);
  a06=arg[12]? arg[12][0] : 0;
  a17=(a00<=a06);
  a16=(a06<=a16);
  a17=(a17&&a16);
  a02=(a02&&a17);
  a17=arg[13]? arg[13][0] : 0;
  a16=(a00<=a17);
  a18=1.0e+16f;
  a18=(a17<=a18);
  a16=(a16&&a18);
  a02=(a02&&a16);
  a16=arg[14]? arg[14][0] : 0;
  a18=(a00<a16);
  a19=(a16<=a03);
  a18=(a18&&a19);
  a02=(a02&&a18);
  a18=-4.2e+01f;
  a19=arg[15]? arg[15][0] : 0;
  a18=(a18<=a19);
  a20=(a19<=a00);
  a18=(a18&&a20);
  a02=(a02&&a18);
  a18=2.1e+01f;
  a20=arg[16]? arg[16][0] : 0;
  a18=(a18<=a20);
  a21=8.4e+01f;
  a21=(a20<=a21);
  a18=(a18&&a21);
  a02=(a02&&a18);
  a18=(a11<a12);
  a02=(a02&&a18);
  a18=(a11<=a08);
  a02=(a02&&a18);
  a08=(a08<=a12);
  a02=(a02&&a08);
  a08=(a13<a14);
  a02=(a02&&a08);
  a08=(a13<=a10);
  a02=(a02&&a08);
  a10=(a10<=a14);
  a02=(a02&&a10);
  a10=arg[17]? arg[17][0] : 0;
  a19=(a19<=a10);
  a20=(a10<=a20);
  a19=(a19&&a20);
  a20=arg[0]? arg[0][6] : 0;
  a08=(a19&&a20);
  a10=(a19?a10:0);
  a18=(!a19);
  a21=arg[0]? arg[0][0] : 0;
  a22=arg[0]? arg[0][2] : 0;
  a23=(a21*a22);
  a24=arg[0]? arg[0][1] : 0;
  a25=arg[0]? arg[0][3] : 0;
  a26=(a24*a25);
  a23=(a23+a26);
  a18=(a18?a23:0);
  a10=(a10+a18);
  a18=(a10/a09);
  a23=(a22/a09);
  a26=(a21*a23);
  a27=2.3809525e+01f;
  a27=(a27*a24);
  a28=(a25/a03);
  a29=(a27*a28);
  a26=(a26+a29);
  a18=(a18-a26);
  a26=casadi_fabs(a18);
  a26=(a09*a26);
  a07=(a07<a26);
  a07=(a08&&a07);
  a04=(a04*a18);
  a26=casadi_sq(a23);
  a29=casadi_sq(a28);
  a26=(a26+a29);
  a26=(a26+a05);
  a04=(a04/a26);
  a23=(a04*a23);
  a23=(a21+a23);
  a23=casadi_fmax(a23,a11);
  a23=casadi_fmin(a23,a12);
  a23=(a07?a23:0);
  a12=(!a07);
  a12=(a12?a21:0);
  a23=(a23+a12);
  a12=(a02?a23:0);
  a11=(!a02);
  a21=(a11?a21:0);
  a12=(a12+a21);
  if (res[0]!=0) res[0][0]=a12;
  a12=4.2e-02f;
  a04=(a04*a28);
  a27=(a27+a04);
  a12=(a12*a27);
  a12=casadi_fmax(a12,a13);
  a12=casadi_fmin(a12,a14);
  a12=(a07?a12:0);
  a07=(!a07);
  a07=(a07?a24:0);
  a12=(a12+a07);
  a07=(a02?a12:0);
  a24=(a11?a24:0);
  a07=(a07+a24);
  if (res[0]!=0) res[0][1]=a07;
  a07=(a02?a10:0);
  a22=(a11?a22:0);
  a07=(a07+a22);
  if (res[0]!=0) res[0][2]=a07;
  a07=1.0e-06f;
  a07=(a07*a17);
  a15=(a15+a07);
  a07=arg[18]? arg[18][0] : 0;
  a22=(a00<=a07);
  a24=(a07<=a09);
  a22=(a22&&a24);
  a24=(a22?a07:0);
  a14=(!a22);
  a13=(a09<a07);
  a27=(a13?a09:0);
  a13=(!a13);
  a07=(a07<a00);
  a07=(!a07);
  a04=arg[0]? arg[0][5] : 0;
  a07=(a07?a04:0);
  a13=(a13?a07:0);
  a27=(a27+a13);
  a14=(a14?a27:0);
  a24=(a24+a14);
  a14=(a23*a10);
  a14=(a24-a14);
  a14=(a15*a14);
  a27=1.0e-03f;
  a17=(a27*a17);
  a13=arg[0]? arg[0][4] : 0;
  a07=(a24-a10);
  a27=(a27*a07);
  a27=(a13+a27);
  a07=(-a16);
  a27=casadi_fmax(a27,a07);
  a27=casadi_fmin(a27,a16);
  a27=(a19?a27:0);
  a16=(!a19);
  a16=(a16?a13:0);
  a27=(a27+a16);
  a17=(a17*a27);
  a14=(a14+a17);
  a14=(a12*a14);
  a17=casadi_sq(a12);
  a17=(a17*a15);
  a17=(a17+a06);
  a14=(a14/a17);
  a17=casadi_fmax(a14,a00);
  a06=(a03-a01);
  a17=casadi_fmin(a17,a06);
  a15=(a02?a17:0);
  a25=(a11?a25:0);
  a15=(a15+a25);
  if (res[0]!=0) res[0][3]=a15;
  a15=(a00<=a14);
  a14=(a14<=a06);
  a15=(a15&&a14);
  a27=(a15?a27:0);
  a15=(!a15);
  a15=(a15?a13:0);
  a27=(a27+a15);
  a15=(a02?a27:0);
  a13=(a11?a13:0);
  a15=(a15+a13);
  if (res[0]!=0) res[0][4]=a15;
  a24=(a02?a24:0);
  a04=(a11?a04:0);
  a24=(a24+a04);
  if (res[0]!=0) res[0][5]=a24;
  a24=(a02?a19:0);
  a11=(a11?a20:0);
  a24=(a24+a11);
  if (res[0]!=0) res[0][6]=a24;
  a00=(a00<a17);
  a01=(a17+a01);
  a01=casadi_fmin(a01,a03);
  a00=(a00?a01:0);
  a00=(a02?a00:0);
  if (res[1]!=0) res[1][0]=a00;
  a19=(!a19);
  a22=(!a22);
  a22=(2.0e+00f*a22);
  a19=(a19+a22);
  a22=4.0e+00f;
  a00=(!a02);
  a22=(a22*a00);
  a19=(a19+a22);
  if (res[2]!=0) res[2][0]=a19;
  a17=(a02?a17:0);
  if (res[3]!=0) res[3][0]=a17;
  a23=(a02?a23:0);
  if (res[4]!=0) res[4][0]=a23;
  a12=(a02?a12:0);
  if (res[5]!=0) res[5][0]=a12;
  a27=(a02?a27:0);
  if (res[6]!=0) res[6][0]=a27;
  a10=(a02?a10:0);
  if (res[7]!=0) res[7][0]=a10;
  a09=(a09*a18);
  a08=(a08?a09:0);
  a02=(a02?a08:0);
  if (res[8]!=0) res[8][0]=a02;
  return 0;
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_step(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem){
  return casadi_f0(arg, res, iw, w, mem);
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_step_checkout(void) {
  return 0;
}

CASADI_SYMBOL_EXPORT void k2_ampc_f32_casadi_step_release(int mem) {
  (void)mem;
}

CASADI_SYMBOL_EXPORT void k2_ampc_f32_casadi_step_incref(void) {
}

CASADI_SYMBOL_EXPORT void k2_ampc_f32_casadi_step_decref(void) {
}

CASADI_SYMBOL_EXPORT casadi_int k2_ampc_f32_casadi_step_n_in(void) { return 19;}

CASADI_SYMBOL_EXPORT casadi_int k2_ampc_f32_casadi_step_n_out(void) { return 9;}

CASADI_SYMBOL_EXPORT casadi_real k2_ampc_f32_casadi_step_default_in(casadi_int i) {
  switch (i) {
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* k2_ampc_f32_casadi_step_name_in(casadi_int i) {
  switch (i) {
    case 0: return "x";
    case 1: return "u_dz_ma";
    case 2: return "gamma";
    case 3: return "eps_norm";
    case 4: return "est_deadband_bar";
    case 5: return "pole_init";
    case 6: return "gain_init_bar_per_ma";
    case 7: return "pole_min";
    case 8: return "pole_max";
    case 9: return "gain_min_bar_per_ma";
    case 10: return "gain_max_bar_per_ma";
    case 11: return "q_p";
    case 12: return "r_w";
    case 13: return "q_int";
    case 14: return "q_int_max_bar_s";
    case 15: return "p_meas_min_bar";
    case 16: return "p_meas_max_bar";
    case 17: return "p_meas";
    case 18: return "p_ref";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* k2_ampc_f32_casadi_step_name_out(casadi_int i) {
  switch (i) {
    case 0: return "x_next";
    case 1: return "u";
    case 2: return "status";
    case 3: return "w";
    case 4: return "pole_hat";
    case 5: return "gain_hat";
    case 6: return "integral";
    case 7: return "p_used";
    case 8: return "pred_error";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* k2_ampc_f32_casadi_step_sparsity_in(casadi_int i) {
  switch (i) {
    case 0: return casadi_s0;
    case 1: return casadi_s1;
    case 2: return casadi_s1;
    case 3: return casadi_s1;
    case 4: return casadi_s1;
    case 5: return casadi_s1;
    case 6: return casadi_s1;
    case 7: return casadi_s1;
    case 8: return casadi_s1;
    case 9: return casadi_s1;
    case 10: return casadi_s1;
    case 11: return casadi_s1;
    case 12: return casadi_s1;
    case 13: return casadi_s1;
    case 14: return casadi_s1;
    case 15: return casadi_s1;
    case 16: return casadi_s1;
    case 17: return casadi_s1;
    case 18: return casadi_s1;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* k2_ampc_f32_casadi_step_sparsity_out(casadi_int i) {
  switch (i) {
    case 0: return casadi_s0;
    case 1: return casadi_s1;
    case 2: return casadi_s1;
    case 3: return casadi_s1;
    case 4: return casadi_s1;
    case 5: return casadi_s1;
    case 6: return casadi_s1;
    case 7: return casadi_s1;
    case 8: return casadi_s1;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_step_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 19;
  if (sz_res) *sz_res = 9;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = 0;
  return 0;
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_step_work_bytes(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 19*sizeof(const casadi_real*);
  if (sz_res) *sz_res = 9*sizeof(casadi_real*);
  if (sz_iw) *sz_iw = 0*sizeof(casadi_int);
  if (sz_w) *sz_w = 0*sizeof(casadi_real);
  return 0;
}

/* k2_ampc_f32_casadi_init:(u_dz_ma,gamma,eps_norm,est_deadband_bar,pole_init,gain_init_bar_per_ma,pole_min,pole_max,gain_min_bar_per_ma,gain_max_bar_per_ma,q_p,r_w,q_int,q_int_max_bar_s,p_meas_min_bar,p_meas_max_bar)->(x0[7]) */
static int casadi_f1(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  (void)iw; (void)w; (void)mem;
  casadi_real a0;
  a0=arg[4]? arg[4][0] : 0;
  if (res[0]!=0) res[0][0]=a0;
  a0=arg[5]? arg[5][0] : 0;
  if (res[0]!=0) res[0][1]=a0;
  a0=0.0e+00f;
  if (res[0]!=0) res[0][2]=a0;
  if (res[0]!=0) res[0][3]=a0;
  if (res[0]!=0) res[0][4]=a0;
  if (res[0]!=0) res[0][5]=a0;
  if (res[0]!=0) res[0][6]=a0;
  return 0;
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_init(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem){
  return casadi_f1(arg, res, iw, w, mem);
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_init_checkout(void) {
  return 0;
}

CASADI_SYMBOL_EXPORT void k2_ampc_f32_casadi_init_release(int mem) {
  (void)mem;
}

CASADI_SYMBOL_EXPORT void k2_ampc_f32_casadi_init_incref(void) {
}

CASADI_SYMBOL_EXPORT void k2_ampc_f32_casadi_init_decref(void) {
}

CASADI_SYMBOL_EXPORT casadi_int k2_ampc_f32_casadi_init_n_in(void) { return 16;}

CASADI_SYMBOL_EXPORT casadi_int k2_ampc_f32_casadi_init_n_out(void) { return 1;}

CASADI_SYMBOL_EXPORT casadi_real k2_ampc_f32_casadi_init_default_in(casadi_int i) {
  switch (i) {
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* k2_ampc_f32_casadi_init_name_in(casadi_int i) {
  switch (i) {
    case 0: return "u_dz_ma";
    case 1: return "gamma";
    case 2: return "eps_norm";
    case 3: return "est_deadband_bar";
    case 4: return "pole_init";
    case 5: return "gain_init_bar_per_ma";
    case 6: return "pole_min";
    case 7: return "pole_max";
    case 8: return "gain_min_bar_per_ma";
    case 9: return "gain_max_bar_per_ma";
    case 10: return "q_p";
    case 11: return "r_w";
    case 12: return "q_int";
    case 13: return "q_int_max_bar_s";
    case 14: return "p_meas_min_bar";
    case 15: return "p_meas_max_bar";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* k2_ampc_f32_casadi_init_name_out(casadi_int i) {
  switch (i) {
    case 0: return "x0";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* k2_ampc_f32_casadi_init_sparsity_in(casadi_int i) {
  switch (i) {
    case 0: return casadi_s1;
    case 1: return casadi_s1;
    case 2: return casadi_s1;
    case 3: return casadi_s1;
    case 4: return casadi_s1;
    case 5: return casadi_s1;
    case 6: return casadi_s1;
    case 7: return casadi_s1;
    case 8: return casadi_s1;
    case 9: return casadi_s1;
    case 10: return casadi_s1;
    case 11: return casadi_s1;
    case 12: return casadi_s1;
    case 13: return casadi_s1;
    case 14: return casadi_s1;
    case 15: return casadi_s1;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* k2_ampc_f32_casadi_init_sparsity_out(casadi_int i) {
  switch (i) {
    case 0: return casadi_s0;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_init_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 16;
  if (sz_res) *sz_res = 1;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = 0;
  return 0;
}

CASADI_SYMBOL_EXPORT int k2_ampc_f32_casadi_init_work_bytes(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 16*sizeof(const casadi_real*);
  if (sz_res) *sz_res = 1*sizeof(casadi_real*);
  if (sz_iw) *sz_iw = 0*sizeof(casadi_int);
  if (sz_w) *sz_w = 0*sizeof(casadi_real);
  return 0;
}


