; Four blocks: reverse the tower D C B A (A on top) into A B C D. Optimal length 8.
(define (problem reverse-4)
  (:domain BLOCKSWORLD)
  (:objects A B C D)
  (:INIT (clear a) (on a b) (on b c) (on c d) (on-table d) (arm-empty))
  (:goal (and (on d c) (on c b) (on b a))))
