// fp_lzc: leading-zero counter, combinational, log2-depth tree.
//
// cnt_o is the number of zeros above the most significant set bit of in_i,
// WIDTH when in_i is all zeros (WIDTH >= 2). The input is padded to a power of
// two with a single 1 just below its LSB, so the tree needs no all-zero
// special case and its root is always valid. A tree rather than a priority
// loop keeps the depth at log2(WIDTH) 2:1 muxes, which matters because the
// count feeds a normalising shifter in the same pipeline stage (fp_add S3).
module fp_lzc #(
  parameter integer WIDTH = 57  // >= 2
) (
  input  wire [WIDTH-1:0]              in_i,
  output wire [$clog2(WIDTH + 1)-1:0] cnt_o
);

  localparam integer LEVELS = $clog2(WIDTH + 1);
  localparam integer P      = 1 << LEVELS;  // padded width, P >= WIDTH + 1

  // in_i at the top, a terminating 1 right below it, zeros after that.
  wire [P-1:0] padded = ({{(P - WIDTH){1'b0}}, in_i} << (P - WIDTH)) |
                        ({{(P - 1){1'b0}}, 1'b1} << (P - WIDTH - 1));

  // Level l has P >> l nodes, each covering 2^l input bits:
  //   g_vld[l].v[j]  any bit set in the node (not built for the root, which
  //                  is always valid thanks to the padding bit),
  //   g_cnt[l].c     l-bit leading-zero count of each node, node j at [j*l +: l].
  genvar l, j;
  generate
    for (l = 1; l < LEVELS; l = l + 1) begin : g_vld
      wire [(P >> l)-1:0] v;
      for (j = 0; j < (P >> l); j = j + 1) begin : g_node
        if (l == 1) begin : g_leaf
          assign v[j] = padded[2*j+1] | padded[2*j];
        end else begin : g_inner
          assign v[j] = g_vld[l-1].v[2*j+1] | g_vld[l-1].v[2*j];
        end
      end
    end

    for (l = 1; l <= LEVELS; l = l + 1) begin : g_cnt
      wire [(P >> l)*l-1:0] c;
      for (j = 0; j < (P >> l); j = j + 1) begin : g_node
        if (l == 1) begin : g_leaf
          assign c[j] = ~padded[2*j+1];
        end else begin : g_inner
          // Upper half has a one: count within it; else all of it plus the lower count.
          assign c[j*l +: l] = g_vld[l-1].v[2*j+1] ?
                               {1'b0, g_cnt[l-1].c[(2*j+1)*(l-1) +: (l-1)]} :
                               {1'b1, g_cnt[l-1].c[(2*j)*(l-1) +: (l-1)]};
        end
      end
    end
  endgenerate

  // The lower valid of the last valid level would only feed the (unbuilt) root valid.
  wire unused_lower_v = g_vld[LEVELS-1].v[0];

  assign cnt_o = g_cnt[LEVELS].c;

endmodule
