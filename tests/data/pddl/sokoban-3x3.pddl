; A 3x3 room (cells cRC), player at c11, a box at c22, a wall at c23.
; Goal: the box in c12, and (negative goals) not in c22, no player in c13.
; The player walks round below the box and pushes it up. Optimal length 4.
(define (problem sokoban-3x3)
  (:domain sokoban-lite)
  (:objects c11 c12 c13 c21 c22 c23 c31 c32 c33 - cell up down left right - direction)
  (:init (player c11) (box c22) (wall c23)
         (adj c11 c12 right) (adj c12 c13 right) (adj c21 c22 right) (adj c22 c23 right)
         (adj c31 c32 right) (adj c32 c33 right)
         (adj c12 c11 left) (adj c13 c12 left) (adj c22 c21 left) (adj c23 c22 left)
         (adj c32 c31 left) (adj c33 c32 left)
         (adj c11 c21 down) (adj c21 c31 down) (adj c12 c22 down) (adj c22 c32 down)
         (adj c13 c23 down) (adj c23 c33 down)
         (adj c21 c11 up) (adj c31 c21 up) (adj c22 c12 up) (adj c32 c22 up)
         (adj c23 c13 up) (adj c33 c23 up))
  (:goal (and (box c12) (not (box c22)) (not (player c13)))))
