/* Guest instruction count for QEMU (TCG plugin), a deterministic proxy for cost: QEMU is not cycle-accurate.
 *
 *   qemu-system-arm ... -plugin build/.../libinsncount.so,out=FILE[,mark=0xADDR]
 *
 * FILE gets "total N" (instructions executed until QEMU exits) and, with mark=, one line "mark K COUNT" per
 * execution of the instruction at ADDR (K = 1, 2, ...; COUNT = instructions executed before it). An image marks
 * section boundaries by calling a noinline function there (e.g. legcal_mark(id)); the cost of a section is the
 * difference of two marks. The plugin API of QEMU 7.2 cannot read guest registers, so the id is not recorded:
 * marks are identified by their order. Without out=, the lines go to stderr.
 *
 * Debian ships no qemu-plugin.h, so the few functions used are declared here exactly as in QEMU 7.2's header
 * (plugin API version 1). One counter for all vCPUs: the Cortex-M images have one. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum qemu_plugin_cb_flags { QEMU_PLUGIN_CB_NO_REGS, QEMU_PLUGIN_CB_R_REGS, QEMU_PLUGIN_CB_RW_REGS };
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb* tb);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void* userdata);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void* userdata);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void* userdata);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb* tb);
struct qemu_plugin_insn* qemu_plugin_tb_get_insn(const struct qemu_plugin_tb* tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn* insn);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn* insn, enum qemu_plugin_op op, void* ptr,
                                                uint64_t imm);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn* insn, qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void* userdata);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

enum { kMaxMarks = 65536 };
static uint64_t insn_count;
static uint64_t mark_addr = UINT64_MAX;
static uint64_t marks[kMaxMarks];
static uint64_t mark_hits;
static char out_path[4096];

static void on_mark(unsigned int vcpu_index, void* userdata) {
  (void)vcpu_index;
  (void)userdata;
  if (mark_hits < kMaxMarks) {
    marks[mark_hits] = insn_count;
  }
  ++mark_hits;
}

static void on_tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb* tb) {
  (void)id;
  const size_t n = qemu_plugin_tb_n_insns(tb);
  for (size_t i = 0; i < n; ++i) {
    struct qemu_plugin_insn* insn = qemu_plugin_tb_get_insn(tb, i);
    /* QEMU 7.2 runs an instruction's callbacks before its inline ops, so a mark sees the count before its own
     * instruction (a mark on the reset handler reads 0). Thumb symbol values carry bit 0; instruction addresses
     * never do. */
    if ((qemu_plugin_insn_vaddr(insn) & ~(uint64_t)1) == mark_addr) {
      qemu_plugin_register_vcpu_insn_exec_cb(insn, on_mark, QEMU_PLUGIN_CB_NO_REGS, NULL);
    }
    qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &insn_count, 1);
  }
}

static void on_plugin_exit(qemu_plugin_id_t id, void* userdata) {
  (void)id;
  (void)userdata;
  FILE* f = out_path[0] != '\0' ? fopen(out_path, "w") : stderr;
  if (f == NULL) {
    fprintf(stderr, "insncount: cannot write %s\n", out_path);
    return;
  }
  fprintf(f, "total %llu\n", (unsigned long long)insn_count);
  for (uint64_t k = 0; k < mark_hits && k < kMaxMarks; ++k) {
    fprintf(f, "mark %llu %llu\n", (unsigned long long)(k + 1), (unsigned long long)marks[k]);
  }
  if (mark_hits > kMaxMarks) {
    fprintf(f, "marks_dropped %llu\n", (unsigned long long)(mark_hits - kMaxMarks));
  }
  if (f != stderr) {
    fclose(f);
  }
}

__attribute__((visibility("default"))) int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t* info, int argc,
                                                               char** argv) {
  (void)info;
  for (int i = 0; i < argc; ++i) {
    if (strncmp(argv[i], "out=", 4) == 0 && strlen(argv[i] + 4) < sizeof out_path) {
      strcpy(out_path, argv[i] + 4);
    } else if (strncmp(argv[i], "mark=", 5) == 0) {
      char* end = NULL;
      mark_addr = strtoull(argv[i] + 5, &end, 0) & ~(uint64_t)1;
      if (end == argv[i] + 5 || *end != '\0') {
        fprintf(stderr, "insncount: bad mark address %s\n", argv[i] + 5);
        return -1;
      }
    } else {
      fprintf(stderr, "insncount: unknown argument %s (want out=FILE, mark=0xADDR)\n", argv[i]);
      return -1;
    }
  }
  qemu_plugin_register_vcpu_tb_trans_cb(id, on_tb_trans);
  qemu_plugin_register_atexit_cb(id, on_plugin_exit, NULL);
  return 0;
}
